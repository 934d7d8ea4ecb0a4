"""Set-up: lattices, the convection cell, test boxes, the initial state."""
