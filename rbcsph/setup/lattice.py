"""Initial particle lattices (NumPy, set-up only).

The lattice matters for accuracy: on a square lattice the fourth moment of the
kernel gradient is anisotropic and the central-force viscosity of a shear wave
depends on its direction; the hexagonal lattice (2-D) and the body-centred cubic
lattice (3-D) have isotropic moments to within 1-1.5 % (docs/method.md §1).
``dr`` is always the mean spacing, (volume per particle)^(1/d).

The smoothing ratio h/dr matters for stability (under a positive pressure some
ratios make the lattice an unstable equilibrium of the SPH energy) and for the
accuracy of a convecting, disordered particle fluid, whose error at fixed h/dr does
not shrink with dr. The defaults, 2.2 in 2-D and 2.0 in 3-D, are stable lattices
with the smallest Nusselt error the measurements of docs/method.md §2 found at an
affordable neighbour count.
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
