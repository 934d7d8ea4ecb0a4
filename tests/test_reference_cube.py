"""The staggered-grid box solver (validation/reference/box3d.py) checks itself.

Coarse grids only: a few seconds in all. Free-fall units (lengths in L,
times in L / sqrt(g alpha dT L)).
"""

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("scipy")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from validation.reference import box3d, cube  # noqa: E402
from validation.reference.box3d import Box  # noqa: E402

NU_SQUARE = 2.1580761  # Chebyshev, square box, Ra 1e4, Pr 0.71 (validation/results/reference.json)
NU_CUBE, NU_CUBE_64 = 1.94088, 1.9446701  # side-parallel roll: extrapolated (+-1e-4) and 64^3 (reference_cube.json)


def _steady(box, pattern="x", spin_up=30.0):
    s, info = cube.converge(box, cube.seed(box, pattern), spin_up=spin_up)
    assert info["converged"]
    return s


def test_operators_are_exact_inverses_and_conservative():
    box = Box((6, 5, 7), 1e4, 0.71)
    rng = np.random.default_rng(0)
    for kinds in ("nnd", "ddn", "ccd", "dnd"):
        f = rng.normal(size=box.shape(kinds))
        g = box3d.solve(f, box, kinds, 0.3)
        assert np.abs(g - 0.3 * box3d.laplacian(g, kinds, box.h) - f).max() < 1e-12
    p = rng.normal(size=box.n)
    grad = [box3d.gradient(box, p, a) for a in range(3)]
    assert np.abs(box3d.divergence(box, grad) - box3d.laplacian(p, "ccc", box.h)).max() < 1e-10
    u = [rng.normal(size=box.shape(box.u_kinds(a))) for a in range(3)]
    phi = box3d.solve(box3d.divergence(box, u), box, "ccc", None)
    u = [u[a] - box3d.gradient(box, phi, a) for a in range(3)]
    assert np.abs(box3d.divergence(box, u)).max() < 1e-12
    energy = sum(np.sum(n * v) for n, v in zip(box3d.advection(box, u), u))
    assert abs(energy) < 1e-12 * sum(np.sum(v * v) for v in u)  # advection does no work


def test_conduction_is_steady_with_nu_one():
    box = Box((8, 8, 8), 1e4, 0.71)
    s = box3d.step(box, box3d.zero_state(box), 0.1)
    assert max(np.abs(f).max() for f in (*s.u, s.theta, s.p)) == 0.0
    assert all(v == 1.0 for v in box3d.nusselt(box, s).values())


def test_square_box_converges_at_second_order_to_chebyshev():
    nus = {}
    for n in (16, 24):
        box = Box((n, n), 1e4, 0.71)
        nu = box3d.nusselt(box, _steady(box))
        assert abs(nu["bottom"] - nu["top"]) < 1e-7 and abs(nu["bottom"] - nu["volume"]) < 1e-7
        nus[n] = nu["bottom"]
    # the error is C h^2, C = 11.9 from the 48..96 grids; the order-2 extrapolation of 16 and 24
    # leaves the h^3 remainder, 4e-4 here
    assert nus[24] - NU_SQUARE == pytest.approx(11.9 / 24**2, rel=0.05)
    assert abs(nus[24] + (nus[24] - nus[16]) / 1.25 - NU_SQUARE) < 1e-3


def test_coarse_cube_roll_within_grid_error_of_fine_value():
    box = Box((16, 16, 16), 1e4, 0.71)
    s = _steady(box)
    nu = box3d.nusselt(box, s)["bottom"]
    c = (NU_CUBE_64 - NU_CUBE) * 64**2  # the h^2 constant of the fine grids
    assert abs(nu - (NU_CUBE + c / 16**2)) < 5e-3  # 16^3 is 1.99899, 0.2 % under the h^2 line
    assert cube.orientation(box, s)["roll"] == "side-parallel"


def test_growth_rate_changes_sign_at_coarse_onset():
    # 12^3 cells: Ra_c = 3209.4 on this grid (3389 in the limit)
    sigma = [box3d.leading_growth(Box((12, 12, 12), ra, 0.71), k=3)[0] for ra in (3100.0, 3300.0)]
    assert sigma[0] < 0.0 < sigma[1]
