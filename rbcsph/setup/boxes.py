"""Periodic boxes of fluid: the set-up of the operator tests and benchmarks."""

from __future__ import annotations

import numpy as np

from rbcsph.setup.lattice import LATTICES, default_smoothing_ratio, jitter, periodic_lattice
from rbcsph.sph.solver import Solver, SolverSettings


def periodic_box(
    eos,
    transport,
    cells,
    spacing: float,
    smoothing_ratio: float | None = None,
    lattice: str | None = None,
    density: float | None = None,
    temperature=None,
    velocity=None,
    jitter_fraction: float = 0.0,
    seed: int = 0,
    **settings,
) -> Solver:
    """A fully periodic box of fluid particles on a lattice.

    Parameters
    ----------
    cells : sequence of int
        Lattice cells per axis (see :func:`rbcsph.setup.lattice.periodic_lattice`).
    spacing : float
        Mean particle spacing dr [m]; h = smoothing_ratio * dr (default
        :func:`rbcsph.setup.lattice.default_smoothing_ratio`).
    lattice : str, optional
        Default "hexagonal" (2-D) or "bcc" (3-D).
    density : float, optional
        Target summed density [kg/m^3]: masses start at density * dr^d and are
        then adjusted (:meth:`Solver.adjust_masses`) so that the kernel sum
        matches it; default 1.0.
    temperature, velocity : callable or array, optional
        Functions of the (N, d) positions, or arrays, for the initial state.
    jitter_fraction : float
        Uniform random displacement of up to this fraction of dr per axis.
    settings : passed to :class:`SolverSettings` (physics=..., time_step=...).
    """
    dim = len(cells)
    smoothing_ratio = smoothing_ratio or default_smoothing_ratio(dim)
    lattice = lattice or LATTICES[dim][0]
    position, box = periodic_lattice(lattice, cells, spacing)
    if jitter_fraction > 0.0:
        position = jitter(position, jitter_fraction * spacing, seed) % box
    evaluate = lambda value: value(position) if callable(value) else value
    particles = {
        "position": position,
        "mass": (1.0 if density is None else density) * spacing**dim,
        "temperature": evaluate(temperature),
        "velocity": 0.0 if velocity is None else evaluate(velocity),
    }
    solver_settings = SolverSettings(
        dim=dim,
        smoothing_length=smoothing_ratio * spacing,
        lower=(0.0,) * dim,
        upper=tuple(float(b) for b in box),
        periodic=(True,) * dim,
        **settings,
    )
    solver = Solver(solver_settings, eos, transport, particles)
    solver.adjust_masses(particles["mass"] / spacing**dim)
    return solver


def box_length(lattice: str, cells, spacing: float) -> np.ndarray:
    """Edge lengths of the periodic box that ``cells`` lattice cells fill."""
    return periodic_lattice(lattice, cells, spacing)[1]
