"""The pairs-once passes against the gather passes.

The density and rates passes visit each pair once and apply the pair functions
from both sides (``Physics(pairs_once=True)``, the default; in stripes when
threads run them); the gather form, where every particle sums over its own
neighbours, is the reference. The physics is the same, so on
the same particle state the two must agree to round-off: density, wall counts,
pressure factors, accelerations and entropy rates (plates included), in a walled
convection cell with the anti-clumping terms and in a 3-D periodic box with the
two-step conduction. The cell-level visit (each pair exactly once) is checked
against brute force in test_neighbours.py.
"""

from pathlib import Path

import numpy as np
import pytest

import rbcsph.config.runtime
from rbcsph.setup.boxes import periodic_box
from rbcsph.config.case import load_case
from rbcsph.fluids.eos import IsobaricEOS, LinearLaw
from rbcsph.build.simulation import time_step_limits
from rbcsph.config.schema import Numerics
from rbcsph.physics.options import PhysicsOptions
from rbcsph.physics.passes import Physics
from rbcsph.build import build_simulation
from rbcsph.fluids.transport import ConstantTransport

CASES = Path(__file__).parents[1] / "cases"
FIELDS = ("density", "wall_neighbours", "pressure_term", "acceleration", "entropy_rate")
# Measured: at most 8e-14 of each field's largest value (summation order differs).
TOLERANCE = 1e-12


@pytest.fixture(scope="module", autouse=True)
def parallel_loops():
    """These boxes are small enough for serial loops (runtime.PARALLEL_MIN_PARTICLES);
    the test session's runtime has several threads, so this makes the loops, and the
    stripes of the pairs-once passes, parallel. A test may switch back to serial."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(rbcsph.config.runtime, "PARALLEL_MIN_PARTICLES", 0)
        yield


def both_ways(solver):
    """The fields above from the pairs-once and the gather passes on the solver's state."""
    p, physics = solver.particles, solver.physics
    results = {}
    for once in (True, False):
        passes = Physics(p, solver.cells, physics.kernel, physics.eos, physics.transport, physics.options,
                         pairs_once=once)
        for _ in range(2):  # the second time on the sums the first left (they must be cleared)
            passes.compute()
        results[once] = {name: p.get(name) for name in FIELDS}
    return results[True], results[False]


def assert_agree(once, gather, context):
    for name in FIELDS:
        scale = np.abs(gather[name]).max()
        assert scale > 0 or name == "wall_neighbours", name
        error = np.abs(once[name] - gather[name]).max() / (scale or 1.0)
        assert error < TOLERANCE, f"{context}: {name} differs by {error:.2e} of its largest value"


@pytest.mark.parametrize("loops", ["parallel", "serial"])
def test_walled_cell_with_anti_clumping_terms(loops, monkeypatch):
    """The convection cell (plates, side walls, artificial pressure, Lennard-Jones
    core and wall barrier) after some convecting steps: every wall branch of the
    rates pair is exercised from both sides; with parallel and with serial loops."""
    if loops == "serial":
        monkeypatch.setattr(rbcsph.config.runtime, "PARALLEL_MIN_PARTICLES", 10**9)
    case = load_case(CASES / "quickstart.toml", ["resolution.particles_per_height=16", "cell.sides=walls",
                                                 "initial.settle_time=0.0"])  # fmt: skip
    simulation = build_simulation(case, write=False)
    solver = simulation.solver
    assert solver.physics.serial_loops is (loops == "serial")
    wall_data = ("wall_axis", "wall_surface", "wall_side")
    walls = solver.get("kind") != 0
    geometry = {name: solver.get(name)[walls] for name in wall_data}
    solver.run(steps=30)
    # The wall geometry is moved for wall particles only; through the reorderings each
    # wall keeps its own, and the state exports 0 for the fluid.
    assert (solver.particles.get("identity") != np.arange(solver.particles.count)).any()  # it was reordered
    state = solver.particles.state()
    for name in wall_data:
        assert np.array_equal(solver.get(name)[walls], geometry[name]), name
        assert not state[name][state["kind"] == 0].any(), name
    once, gather = both_ways(solver)
    kind = solver.particles.get("kind")
    assert (gather["wall_neighbours"][kind == 0] > 0).any() and (gather["wall_neighbours"][kind == 0] == 0).any()
    assert np.abs(gather["entropy_rate"][kind != 0]).max() > 0  # the plates exchange heat
    assert_agree(once, gather, "walled cell")


@pytest.fixture(scope="module")
def box_3d():
    eos = IsobaricEOS(
        LinearLaw(density=1.0, expansion=0.05, heat_capacity=1.0, reference_temperature=1.0),
        pressure=1.0,
        sound_speed=1.0,
    )
    solver = periodic_box(
        eos,
        ConstantTransport(0.02, 0.02),
        (10, 10, 10),  # 3 cells along y and z at the 3-D default h/dr: the smallest periodic stencil
        spacing=1.0,
        temperature=lambda x: 1.0 + 0.1 * np.sin(2 * np.pi * x[:, 0] / 12.0),
        velocity=lambda x: 0.05 * np.random.default_rng(2).standard_normal(x.shape),
        jitter_fraction=0.2,
        seed=4,
        physics=PhysicsOptions.bare(3, background_pressure=-0.02, conduction="two_step",
                               particle_spacing=1.0, artificial_pressure=0.2, lennard_jones_strength=0.025,
                               lennard_jones_radius=0.6, lennard_jones_fluid=True),
        time_step=time_step_limits(Numerics(dt=0.05)),
    )
    solver.run(steps=5)
    return solver


def test_periodic_3d_box_two_step_conduction(box_3d):
    """3-D rows (four forward rows of eight), the periodic seams on every axis,
    the two-step conduction and the fluid Lennard-Jones core."""
    once, gather = both_ways(box_3d)
    assert_agree(once, gather, "3-D periodic box")
    # Pairwise forces: zero net force on a periodic box, to round-off.
    mass = box_3d.particles.get("mass")
    net = (mass[:, None] * once["acceleration"]).sum(axis=0)
    assert np.abs(net).max() < 1e-12 * (mass[:, None] * np.abs(once["acceleration"])).sum()


@pytest.mark.parametrize("arch, once", [("cpu", True), ("cuda", False)])
def test_default_is_pairs_once_on_the_cpu_only(arch, once, box_3d, monkeypatch):
    """The stripes are a few long serial loops: the CPU default, not a GPU's (whose path,
    gather loops and the parallel sort, RBCSPH_DEVICE_PATH=1 also selects on the CPU)."""
    import dataclasses

    import rbcsph.config.runtime as runtime

    monkeypatch.setattr(runtime, "_current", dataclasses.replace(runtime.current_settings(), arch=arch))
    physics = box_3d.physics
    made = Physics(box_3d.particles, box_3d.cells, physics.kernel, physics.eos, physics.transport, physics.options)
    assert made.pairs_once is once
    monkeypatch.undo()
    monkeypatch.setenv("RBCSPH_DEVICE_PATH", "1")
    made = Physics(box_3d.particles, box_3d.cells, physics.kernel, physics.eos, physics.transport, physics.options)
    assert made.pairs_once is False
