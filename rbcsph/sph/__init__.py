"""The SPH core: particles, kernel, cell list, integrator, solver."""
