"""Configuration: the case schema and the Taichi runtime."""
