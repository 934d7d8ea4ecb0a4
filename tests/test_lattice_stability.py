"""Stability of the starting lattice under a background pressure (rbcsph.setup.lattice).

With P = 0.25 rho c^2, a hexagonal lattice at h/dr = 1.5 is an unstable
equilibrium (alternate rows start to slide: noise grows ~700x in 120 dr/c),
while at the 2-D default h/dr = 2.2 (and at 1.7) the noise stays put. This
test guards the default against a change that would bring the instability back.
"""

import numpy as np
import pytest

from rbcsph.setup.boxes import periodic_box
from rbcsph.fluids.eos import IsobaricEOS, LinearLaw
from rbcsph.setup.lattice import default_smoothing_ratio
from rbcsph.build.simulation import time_step_limits
from rbcsph.config.schema import Numerics
from rbcsph.physics.options import PhysicsOptions
from rbcsph.fluids.transport import ConstantTransport


def noise_growth(smoothing_ratio, background=0.25, duration=120.0):
    eos = IsobaricEOS(
        LinearLaw(density=1.0, expansion=1e-6, heat_capacity=1.0, reference_temperature=1.0),
        pressure=1.0,
        sound_speed=1.0,
    )
    rng = np.random.default_rng(0)
    solver = periodic_box(
        eos,
        ConstantTransport(1e-4, 1e-4),
        (24, 12),
        1.0,
        smoothing_ratio=smoothing_ratio,
        temperature=1.0,
        velocity=lambda x: 1e-6 * rng.standard_normal(x.shape),
        physics=PhysicsOptions.bare(2, background_pressure=background),
        time_step=time_step_limits(Numerics()),
    )
    start = np.abs(solver.get("velocity")).max()
    solver.run(until=duration)
    return np.abs(solver.get("velocity")).max() / start


def test_default_lattice_is_stable_under_background_pressure():
    assert default_smoothing_ratio(2) == pytest.approx(2.2)
    assert noise_growth(default_smoothing_ratio(2)) < 3.0


def test_hexagonal_lattice_at_h_1_5_is_unstable():
    assert noise_growth(1.5) > 30.0
