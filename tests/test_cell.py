"""The convection cell against what physics demands of it (docs/physics.md §5, §7):

1. a fluid without a temperature difference, gravity on, side walls on, stays at rest;
2. the conduction case stays linear with Nu = 1 at both plates, from the plate
   heat rates over the exact conductive rate lambda dT A / L (no normalisation by
   a measured static flux);
3. the energy budget closes: the change of the fluid's total energy equals the
   heat the plates gave it.
"""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from rbcsph.config.case import case_from_dict
from rbcsph.run.diagnostics import profile
from rbcsph.build import build_simulation
from rbcsph.run.summary import non_boussinesq
from rbcsph.setup.initial_state import Plates
from rbcsph.sph.lattice_sums import lattice_conductivity

CASES = Path(__file__).parents[1] / "cases"


def case_dict(name):
    with (CASES / name).open("rb") as stream:
        return tomllib.load(stream)


def test_quiescent_box_stays_at_rest():
    """T_hot = T_cold: max speed after one free-fall time of the matching
    convective case (quickstart's fluid, U_ff = 7.0 cm/s) below 1e-3 U_ff."""
    data = case_dict("quickstart.toml")
    fluid = data["fluid"]
    del fluid["rayleigh"], fluid["prandtl"]
    matching = {"free_fall_velocity": 0.0700, "free_fall_time": 0.1428}  # Ra = 1e4 quickstart
    case = case_from_dict(
        data,
        "quiescent",
        [
            "cell.sides=walls",
            "cell.aspect_ratio=1.0",
            "resolution.particles_per_height=16",
            "plates.t_hot=300.0",
            "plates.t_cold=300.0",
            "fluid.viscosity=8.4e-6",
            "fluid.conductivity=1.18e-2",
            "numerics.sound_speed=1.4",
            "initial.perturbation=none",
        ],
    )
    simulation = build_simulation(case, write=False)
    solver = simulation.solver
    speeds = []
    while solver.time < matching["free_fall_time"]:
        solver.run(steps=50)
        speeds.append(np.linalg.norm(solver.get("velocity"), axis=1).max())
    assert max(speeds) < 1e-3 * matching["free_fall_velocity"], f"max speed {max(speeds):.3e} m/s"
    assert simulation.record()["escaped"] == 0


@pytest.fixture(scope="module")
def conduction_run():
    case = case_from_dict(case_dict("conduction.toml"), "conduction", ["resolution.particles_per_height=16"])
    simulation = build_simulation(case, write=False)
    simulation.solver.run(until=case.run.t_end)  # one diffusion time
    return simulation


def test_conduction_profile_is_linear(conduction_run):
    sim = conduction_run
    z, temperature = profile(sim.solver, sim.geometry.height, bins=sim.geometry.layers[-1])
    d = sim.description
    expected = Plates(d.t_hot, d.t_cold, d.height).conduction_temperature(z)
    error = np.max(np.abs(temperature - expected)) / sim.fluid.temperature_difference
    assert error < 0.01, f"profile error {error:.4f} dT"


def test_conduction_nusselt_is_the_lattice_conductivity(conduction_run):
    """Both plates pass lambda dT A / L times the lattice's conduction ratio
    M / (1 + delta)^2 (rbcsph/sph/lattice_sums.py; 0.9970 on the hexagonal lattice at
    h/dr 2.2): no deficit beyond the interior operator's, so none at the plates. The
    tolerance is the stretch of the lattice to fit L/dr 16 (< 2 %, the ratio moves by
    1e-4); h/dr 2.0 would be 1.3e-3 lower, a plate offset of 0.1 dr about 1 % off."""
    sim, record = conduction_run, conduction_run.record()
    expected = lattice_conductivity(sim.solver.kernel, sim.geometry.lattice, sim.geometry.spacing)
    assert record["nusselt_bottom"] == pytest.approx(expected["conductivity_ratio"], abs=3e-4)
    assert record["nusselt_top"] == pytest.approx(expected["conductivity_ratio"], abs=3e-4)
    assert record["escaped"] == 0
    assert record["max_speed"] < 1e-3 * conduction_run.fluid.free_fall_velocity


def test_conduction_centre_temperature_and_boundary_layers(conduction_run):
    """Boussinesq conduction: centre at the plates' mean, both layers L / (2 Nu)."""
    sim, record = conduction_run, conduction_run.record()
    t_mean = 0.5 * (sim.description.t_hot + sim.description.t_cold)
    assert abs(record["centre_temperature"] - t_mean) < 1e-3 * sim.fluid.temperature_difference
    summary = {"nusselt_bottom_mean": record["nusselt_bottom"], "nusselt_top_mean": record["nusselt_top"]}
    layers = non_boussinesq(sim, np.array([record["centre_temperature"]]), summary)
    for side in ("bottom", "top"):
        expected = sim.geometry.height / (2.0 * summary[f"nusselt_{side}_mean"])
        assert layers[f"boundary_layer_{side}"] == pytest.approx(expected, rel=2e-3)


@pytest.mark.parametrize("barrier", ["none", "lennard_jones"])
def test_energy_budget_closes(barrier):
    """Closed convecting box: E(t) - E(0) = heat given by the plates, within 1 %
    of the heat that flowed through the cell; without the Lennard-Jones core and
    with it (the default: conservative, its potential is part of the energy)."""
    extra = ["numerics.lennard_jones=false"] if barrier == "none" else []
    case = case_from_dict(
        case_dict("quickstart.toml"),
        "budget",
        ["cell.sides=walls", "cell.aspect_ratio=1.0", "resolution.particles_per_height=16",
         "initial.perturbation=random", "initial.amplitude=0.3", *extra],  # fmt: skip
    )
    simulation = build_simulation(case, write=False)
    solver = simulation.solver
    start = solver.totals()["total_energy"]
    solver.run(until=2.0 * simulation.fluid.free_fall_time)
    change = solver.totals()["total_energy"] - start
    heat = simulation.diagnostics.plate_heat()  # absorbed by each plate
    supplied = -(heat["bottom"] + heat["top"])
    throughput = abs(heat["bottom"])
    assert throughput > 0
    assert abs(change - supplied) < 0.01 * throughput, f"dE = {change:.4e} J, plates gave {supplied:.4e} J"


def test_wall_barrier_radius_acts_on_force_and_potential():
    """numerics.lennard_jones_wall_range widens the barrier of the fluid-wall pairs
    only: a fluid particle 0.75 dr from a wall particle feels it (force and
    potential) with r0 = dr, and not with the 0.5 dr default."""
    results = {}
    for label, extra in (("default", []), ("wide", ["numerics.lennard_jones_wall_range=1.0"])):
        case = case_from_dict(case_dict("quickstart.toml"), "barrier",
                              ["resolution.particles_per_height=12", "initial.settle_time=0.0", *extra])  # fmt: skip
        sim = build_simulation(case, write=False)
        solver, spacing = sim.solver, sim.geometry.spacing  # r0 = range x spacing
        kind, position = solver.particles.get("kind"), solver.particles.get("position")
        bottom = np.flatnonzero((kind != 0) & (position[:, -1] < 0.0))
        wall = bottom[np.argmax(position[bottom, -1])]  # in the bottom plate's first layer
        fluid = np.flatnonzero(kind == 0)
        mover = fluid[np.argmin(np.linalg.norm(position[fluid] - position[wall], axis=1))]
        identity = solver.particles.get("identity")[mover]
        position[mover] = position[wall] + np.array([0.0, 0.75 * spacing])
        solver.particles.set("position", position)
        solver.cells.build(solver.particles)
        solver.refresh()
        where = int(np.flatnonzero(solver.particles.get("identity") == identity)[0])
        results[label] = (solver.physics.energy_terms()[where, 3], solver.particles.get("acceleration")[where, -1])
    (potential_default, lift_default), (potential_wide, lift_wide) = results["default"], results["wide"]
    assert potential_wide > potential_default  # the barrier's potential is counted
    assert lift_wide > lift_default  # and it pushes the particle away from the wall


@pytest.mark.parametrize("barrier_range", [0.25, 0.0])
def test_no_particle_reaches_a_plate_surface(barrier_range):
    """A fluid particle of the first row, shot at the bottom plate at 0.1 c between two wall
    particles, turns back 0.2 dr above the surface with the surface barrier (the default
    radius 0.25 dr); without the barrier it goes 0.66 dr through."""
    data = case_dict("quickstart.toml")
    case = case_from_dict(data, "shoot", ["resolution.particles_per_height=12", "initial.settle_time=0.0",
                                          "cell.sides=walls", "cell.aspect_ratio=1.0",
                                          f"numerics.surface_barrier_range={barrier_range}"])  # fmt: skip
    simulation = build_simulation(case, write=False)
    solver, p = simulation.solver, simulation.solver.particles
    kind, position = p.get("kind"), p.get("position")
    fluid = np.flatnonzero(kind == 0)
    first_row = fluid[np.argsort(position[fluid, -1])[:6]]
    mover = first_row[np.argmin(np.abs(position[first_row, 0] - 0.5 * simulation.geometry.widths[0]))]
    identity = p.get("identity")[mover]
    velocity = p.get("velocity")
    velocity[mover] = [0.0, -0.1 * simulation.fluid.sound_speed]
    p.set("velocity", velocity)
    solver.refresh()
    lowest = np.inf
    for _ in range(300):
        solver.step()
        where = np.flatnonzero(p.get("identity") == identity)[0]
        lowest = min(lowest, p.get("position")[where, -1] / simulation.geometry.spacing)
    assert lowest > 0.15 if barrier_range > 0.0 else lowest < 0.0
