"""The physics of one step: pair terms and the passes that sum them."""
