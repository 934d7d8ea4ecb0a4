"""Several steps per kernel launch (rbcsph.sph.fused_steps) against one launch per pass.

A solver whose loops are serial (one thread, or few particles) runs its steps inside one
launch, with the time step computed in Taichi scope. It must be the same integrator:
the same state and time step as the step-by-step path after many steps, in the
periodic cell and in a closed box (side-wall image conduction), the same landing on an
end time and the same stop at an output time, and a NaN must still stop the run.
"""

import dataclasses
import math

import numpy as np
import pytest

from conftest import standard_case
from rbcsph.build import build_simulation


def pair(**sections):
    """Two copies of a cell: fused steps, and one launch per pass."""
    fused, launches = (build_simulation(standard_case(**sections), write=False) for _ in range(2))
    assert fused.solver.fused is not None
    launches.solver.fused = None
    return fused.solver, launches.solver


def assert_same_state(a, b):
    for name in ("position", "velocity", "entropy", "density", "entropy_rate"):
        np.testing.assert_allclose(a.get(name), b.get(name), rtol=1e-12, atol=1e-300, err_msg=name)
    assert a.step_count == b.step_count
    assert a.time == pytest.approx(b.time, rel=1e-14) and a.dt == pytest.approx(b.dt, rel=1e-12)
    assert a.dt_constraint == b.dt_constraint


@pytest.fixture(scope="module")
def periodic():
    return pair()


@pytest.mark.parametrize("sections", [{}, {"cell": {"sides": "walls", "aspect_ratio": 1.0}}], ids=["periodic", "box"])
def test_fused_steps_equal_the_step_by_step_path(sections, periodic):
    fused, launches = periodic if not sections else pair(**sections)
    for solver in (fused, launches):
        solver.advance(150)
    assert_same_state(fused, launches)
    # the box case exercises the side-wall image conduction inside the fused loop
    assert fused.physics.has_side_walls == bool(sections)


def test_landing_on_an_end_time_and_stopping_at_an_output_time(periodic):
    fused, launches = periodic
    until = fused.time + 7.5 * fused.dt
    for solver in (fused, launches):
        assert solver.advance(1000, t_end=until) == 8  # seven steps and a half one
        assert solver.time == until
    stop = until + 3.5 * fused.dt
    for solver in (fused, launches):
        assert solver.advance(1000, t_stop=stop) == 4  # the first step that reaches it
    assert fused.time >= stop and fused.time - fused.dt < stop
    assert_same_state(fused, launches)


def test_a_non_finite_state_stops_the_fused_steps(periodic):
    fused, _ = periodic
    velocity = fused.particles.get("velocity")
    fluid = np.flatnonzero(fused.particles.get("kind") == 0)
    velocity[fluid[0]] = math.nan
    fused.particles.set("velocity", velocity)
    with pytest.raises(FloatingPointError, match="NaN or Inf"):
        fused.advance(10)


def test_the_wall_time_measurement_leaves_the_run_bitwise_unchanged():
    """``info`` and ``run`` time a run's own steps before it starts (rbcsph.run.timing) and
    put its state back: the run then continues exactly as one that was not measured."""
    from rbcsph.run.timing import measure_run_cost

    measured, plain = (build_simulation(standard_case(), write=False) for _ in range(2))
    cost = measure_run_cost(measured, seconds=0.05)
    assert cost.steps_measured > 0 and cost.seconds_per_step > 0
    assert set(cost.seconds_per_action) == {"diagnostics", "health"} and cost.seconds_per_action["diagnostics"] > 0
    assert measured.solver.step_count == 0 and measured.solver.time == 0.0
    # A run of three steps is measured over three (after the one that compiles), and twice
    # measured is still the unmeasured run below.
    measured.control = dataclasses.replace(measured.control, max_steps=3)
    assert measure_run_cost(measured, seconds=10.0).steps_measured == 3
    for sim in (measured, plain):
        sim.solver.advance(40)
    for name in ("position", "velocity", "entropy", "entropy_rate"):
        assert np.array_equal(measured.solver.get(name), plain.solver.get(name)), name
    assert measured.solver.dt == plain.solver.dt
