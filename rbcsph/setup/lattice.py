"""Initial particle lattices (NumPy, set-up only).

The lattice matters for accuracy: on a square lattice the fourth moment of
the kernel gradient is anisotropic, and the central-force viscosity of a shear
wave along an axis comes out at 0.88 of the input at h/dr = 1.5 (0.96 at 2.0;
docs/method.md §1). The hexagonal lattice in 2-D has isotropic fourth-rank lattice
sums, which puts the same moment within 1 % for h/dr >= 1.3; in 3-D the
body-centred cubic lattice is within 1.5 % at h/dr = 1.5 (simple cubic: 0.93).
``dr`` is always the mean spacing, (volume per particle)^(1/d).

The smoothing ratio matters for stability: under a positive pressure P (the
background pressure against tensile instability) a lattice can be an unstable
equilibrium of the SPH energy. Measured in a periodic box at P = 0.25 rho c^2
(benchmarked growth of 1e-6 noise over 120 dr/c): the hexagonal lattice grows
by ~700x at h/dr = 1.45-1.5 and ~8x at 2.0 (alternate rows sliding), but stays
at the noise level at 1.2-1.4 and 1.7-1.8 and 2.2; bcc grows at 1.4-1.5 and 2.0
and is stable at 1.3 and 1.7-1.8; the square lattice grows slowly at 1.5 and is
stable at 2.0.

It also sets the accuracy of a convecting (disordered) particle fluid, which
no lattice test sees: at fixed h/dr the SPH error has a part that does not
shrink with dr (the particle-noise, or discretisation, error). Measured in the
periodic Ra = 1e4 cell (docs/validation.md §5): Nu is 5 % low at h/dr = 1.7 at
every L/dr from 16 to 32; at L/dr = 24 it is 2.2 % low at 2.0, 1.2 % at 2.2 and
0.8 % at 2.4, and the velocity noise left over a smooth fit falls from 6.6 % to
4.7 % of the rms speed. Without the repulsive core (docs/method.md §4) a particle
got through a plate at 2.4. Hence the 2-D default 2.2 (stable
hexagonal lattice, ~57 neighbours). In 3-D the periodic roll cell at Ra = 5000
(docs/validation.md §7) gives Nu 2.6 % low at h/dr 1.7 and 0.6 % low at 2.0,
so the 3-D default is 2.0 (~270 neighbours); the shipped cases have no
background pressure, under which bcc at 2.0 would drift off its lattice.
"""


from __future__ import annotations

import math

import numpy as np

LATTICES = {2: ("hexagonal", "square"), 3: ("bcc", "cubic")}
#: Default h / dr per dimension: see the module docstring.
DEFAULT_SMOOTHING_RATIOS = {2: 2.2, 3: 2.0}


def default_smoothing_ratio(dim: int) -> float:
    """rbcsph's default h / dr in ``dim`` dimensions (module docstring)."""
    return DEFAULT_SMOOTHING_RATIOS[dim]


def lattice_cell(kind: str, dim: int, spacing: float):
    """(cell edge lengths, basis offsets) of a lattice of mean spacing ``spacing``.

    A rectangular box of ``n_d`` cells along each axis holds ``n_d * edge_d``
    and is periodic for the lattice.
    """
    if dim not in LATTICES or kind not in LATTICES[dim]:
        raise ValueError(f"lattice {kind!r} is not available in {dim}-D; choose from {LATTICES.get(dim)}")
    if kind == "square":
        return np.array([spacing, spacing]), np.zeros((1, 2))
    if kind == "cubic":
        return np.array([spacing] * 3), np.zeros((1, 3))
    if kind == "hexagonal":
        # Two rows per cell; area per particle a^2 sqrt(3)/2 = spacing^2.
        a = spacing * math.sqrt(2.0 / math.sqrt(3.0))
        edge = np.array([a, a * math.sqrt(3.0)])
        return edge, np.array([[0.0, 0.0], [0.5 * a, 0.5 * edge[1]]])
    a = spacing * 2.0 ** (1.0 / 3.0)  # bcc: two particles per cube of edge a
    return np.array([a, a, a]), np.array([[0.0, 0.0, 0.0], [0.5 * a, 0.5 * a, 0.5 * a]])


def periodic_lattice(kind: str, cells, spacing: float, origin=None) -> tuple[np.ndarray, np.ndarray]:
    """Particles of a lattice filling ``cells`` lattice cells per axis.

    Returns (positions (N, d), box length per axis). Particles are offset by a
    quarter spacing from the box faces so that none sits on a cell boundary.
    """
    cells = tuple(int(c) for c in cells)
    dim = len(cells)
    edge, basis = lattice_cell(kind, dim, spacing)
    grids = np.meshgrid(*[np.arange(c) for c in cells], indexing="ij")
    corners = np.stack([g.ravel() for g in grids], axis=1) * edge
    positions = (corners[:, None, :] + basis[None, :, :]).reshape(-1, dim)
    positions += 0.25 * spacing if origin is None else np.asarray(origin)
    return positions, np.asarray(cells) * edge


def jitter(positions: np.ndarray, amplitude: float, seed: int) -> np.ndarray:
    """Positions displaced uniformly by up to ``amplitude`` per axis (seeded)."""
    rng = np.random.default_rng(seed)
    return positions + rng.uniform(-amplitude, amplitude, positions.shape)
