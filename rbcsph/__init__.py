"""rbcsph: Rayleigh-Benard convection by entropic Smoothed Particle Hydrodynamics.

Importing this package has no side effects: Taichi is not initialised and no
field is allocated. Call :func:`rbcsph.config.runtime.init_taichi` (the CLI does) and
then build a :class:`Solver`, or a :class:`Simulation` with :func:`build_simulation`.
"""

from importlib import import_module

__version__ = "0.1.0"

# Public names resolved lazily so that `import rbcsph` stays cheap.
_LAZY = {
    "init_taichi": "rbcsph.config.runtime",
    "Solver": "rbcsph.sph.solver",
    "SolverSettings": "rbcsph.sph.solver",
    "Simulation": "rbcsph.run.simulation",
    "build_simulation": "rbcsph.build",
    "load_case": "rbcsph.config.case",
    "CaseError": "rbcsph.config.case",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'rbcsph' has no attribute {name!r}")
