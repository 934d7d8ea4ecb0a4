"""The odd-even (checkerboard) temperature mode on a square lattice
(docs/physics.md §3): the SPH gradient of T_ij = T0 + dT (-1)^(i+j) vanishes, so the
thesis's two-step conduction form carries no heat for it and never damps it;
the one-step pairwise form damps it fast. This is why "pairwise" is the default.
"""

import numpy as np
import pytest

from rbcsph.setup.boxes import periodic_box
from rbcsph.fluids.eos import IsobaricEOS, LinearLaw
from rbcsph.build.simulation import time_step_limits
from rbcsph.config.schema import Numerics
from rbcsph.physics.options import PhysicsOptions
from rbcsph.fluids.transport import ConstantTransport

DIFFUSIVITY = 0.1  # m^2/s with dr = 1 m, rho = c_p = 1
AMPLITUDE = 1e-3
SMOOTHING_RATIO = 1.5


def checkerboard_decay(conduction, steps=50):
    eos = IsobaricEOS(
        LinearLaw(density=1.0, expansion=1e-6, heat_capacity=1.0, reference_temperature=1.0),
        pressure=1.0,
        sound_speed=0.2,
    )
    parity = lambda x: (-1.0) ** (np.floor(x[:, 0]) + np.floor(x[:, 1]))
    solver = periodic_box(
        eos,
        ConstantTransport(1e-3, DIFFUSIVITY),
        (24, 24),
        1.0,
        smoothing_ratio=SMOOTHING_RATIO,
        lattice="square",
        temperature=lambda x: 1.0 + AMPLITUDE * parity(x),
        physics=PhysicsOptions.bare(2, conduction=conduction),
        time_step=time_step_limits(Numerics()),
    )
    mode = parity(solver.get("position"))
    amplitude = lambda: np.sum((solver.get("temperature") - 1.0) * mode) / mode.size
    rate = -np.sum(solver.get("temperature") * solver.get("entropy_rate") * mode) / mode.size / amplitude()
    start = amplitude()
    solver.run(steps=steps)
    h2 = (SMOOTHING_RATIO * 1.0) ** 2
    return rate * h2 / DIFFUSIVITY, amplitude() / start, solver.time * DIFFUSIVITY / h2


def test_two_step_form_leaves_checkerboard_undamped():
    rate, remaining, elapsed = checkerboard_decay("two_step")
    assert abs(rate) < 1e-9  # zero to round-off (in units of kappa/h^2)
    assert remaining == pytest.approx(1.0, abs=1e-6)
    assert elapsed > 1.0  # over more than one diffusion time of a kernel width


def test_pairwise_form_damps_checkerboard():
    rate, remaining, elapsed = checkerboard_decay("pairwise", steps=20)
    # Measured: 6.46 kappa/h^2 at h = 1.5 dr, about 0.15 of kappa |k|^2 of this
    # shortest lattice wave (|k| = pi sqrt(2)/dr): the SPH operator is a smoothed
    # Laplacian, but it damps the mode within a few kernel diffusion times.
    assert rate > 5.0
    assert remaining < np.exp(-0.5 * rate * elapsed)
