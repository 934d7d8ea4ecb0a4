"""Lattice sums of the kernel: what the SPH operators give on a perfect lattice.

At rest the particles sit on (nearly) the start lattice, and the discrete
operators differ from the continuous ones by lattice sums that do not shrink with
dr at fixed h/dr (docs/method.md §1). For the pairwise conduction (docs/physics.md §3)
a linear profile T = T0 - G z carries, through any lattice plane, the flux

    q = lambda G * M / (1 + delta)^2,
    M = V0 sum_b z_b^2 (-W'(r_b)/r_b),     1 + delta = V0 sum_b W(r_b),

with V0 = dr^d the volume per lattice site: M is the operator's second moment
(1 for the continuous kernel) and 1 + delta the error of the summed density, which
makes each particle's volume m/rho = V0 / (1 + delta) and enters once for each
particle of a pair. That ratio is the plate Nusselt number of the conduction state
(tests/test_cell.py).
"""

from __future__ import annotations

import numpy as np

from rbcsph.setup.lattice import lattice_cell


def lattice_neighbours(kind: str, dim: int, spacing: float, radius: float) -> np.ndarray:
    """Offsets (n, d) from one lattice site to every other site closer than ``radius``."""
    edge, basis = lattice_cell(kind, dim, spacing)
    reach = int(np.ceil(radius / edge.min())) + 1
    grids = np.meshgrid(*[np.arange(-reach, reach + 1)] * dim, indexing="ij")
    corners = np.stack([g.ravel() for g in grids], axis=1) * edge
    offsets = (corners[:, None, :] + basis[None, :, :]).reshape(-1, dim) - basis[0]
    distance = np.linalg.norm(offsets, axis=1)
    return offsets[(distance > 0.0) & (distance < radius)]


def lattice_conductivity(kernel, kind: str, spacing: float) -> dict:
    """Second moment, summed-density error and conductivity ratio of a lattice.

    ``kernel`` is a :class:`rbcsph.sph.kernel.WendlandC2` (its ``evaluate`` runs the
    solver's own kernel functions); ``kind`` and ``spacing`` as
    :func:`rbcsph.setup.lattice.lattice_cell`. The moment is along the last axis
    (the direction of the heat flux between the plates).
    """
    dim = kernel.dim
    offsets = lattice_neighbours(kind, dim, spacing, kernel.support)
    r = np.linalg.norm(offsets, axis=1)
    values = kernel.evaluate(np.concatenate([[0.0], r]))
    site_volume = spacing**dim
    summed_density_error = site_volume * np.sum(values["value"]) - 1.0
    second_moment = site_volume * np.sum(offsets[:, -1] ** 2 * -values["derivative_over_r"][1:])
    return {
        "second_moment": float(second_moment),
        "summed_density_error": float(summed_density_error),
        "conductivity_ratio": float(second_moment / (1.0 + summed_density_error) ** 2),
    }
