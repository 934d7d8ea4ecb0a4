"""Adiabatic side walls (docs/method.md §3): a closed box conducts like the periodic cell.

* Below onset, from the conduction state at rest, both plates pass the conductive
  heat flux (Nu = 1 within the hexagonal lattice's own conductivity, 0.997 at h/dr
  2.2), the plate flux is flat from wall to wall beyond one smoothing length of the
  corners, and no flow builds up. With non-conducting side-wall particles
  (``numerics.side_wall_heat = "insulating"``) the same box passes 3-4 % too little
  heat and a one-roll flow grows from rest: the test would catch that.
* The image pairs conserve energy exactly and produce entropy.

(The energy test changes the mirror box's state: it runs last.)
"""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from rbcsph.config.case import case_from_dict
from rbcsph.sph.particles import FLUID, ISOTHERMAL_WALL
from rbcsph.build import build_simulation

CASES = Path(__file__).parents[1] / "cases"
DIFFUSION_TIME = 3.8  # L^2 / kappa of cases/conduction.toml [s]


def conduction_box(side_wall_heat, aspect_ratio=1.0, particles_per_height=24):
    with (CASES / "conduction.toml").open("rb") as stream:
        data = tomllib.load(stream)
    case = case_from_dict(data, "conduction_box", [
        "cell.sides=walls", f"cell.aspect_ratio={aspect_ratio}", f"resolution.particles_per_height={particles_per_height}",
        "initial.perturbation=none", f"numerics.side_wall_heat={side_wall_heat}"])  # fmt: skip
    return build_simulation(case, write=False)


def plate_columns(simulation):
    """Heat from the bottom plate per lattice column, over the conductive rate of a column,
    and the columns' centres [m] (plate particles under a side wall conduct nothing)."""
    p, g = simulation.solver.particles, simulation.geometry
    plate = simulation.plate[p.get("identity")]
    bottom = (plate < 0) & (p.get("kind") == ISOTHERMAL_WALL)
    heat = -(p.get("temperature") * p.get("entropy_rate"))[bottom]
    x = p.get("position")[bottom, 0]
    column = np.floor(x / g.spacings[0]).astype(int)
    inside = (column >= 0) & (column < g.layers[0])
    sums = np.bincount(column[inside], weights=heat[inside], minlength=g.layers[0])
    conductive = simulation.fluid.conductivity * simulation.fluid.temperature_difference / g.height * g.spacings[0]
    return (np.arange(g.layers[0]) + 0.5) * g.spacings[0], sums / conductive


def one_roll(simulation):
    """Mean v_z of the left half minus that of the right half, over kappa / L."""
    p, g = simulation.solver.particles, simulation.geometry
    fluid = p.get("kind") == FLUID
    x, v = p.get("position")[fluid], p.get("velocity")[fluid]
    left = x[:, 0] < 0.5 * g.widths[0]
    return (v[left, -1].mean() - v[~left, -1].mean()) / (simulation.fluid.diffusivity / g.height)


@pytest.fixture(scope="module")
def boxes():
    """Both treatments, run for 0.2 diffusion times from the conduction state at rest,
    with the kinetic energy at 0.1 and 0.2 diffusion times."""
    runs = {}
    for treatment in ("mirror", "insulating"):
        simulation = conduction_box(treatment)
        simulation.kinetic_energies = []
        for fraction in (0.1, 0.2):
            simulation.solver.run(until=fraction * DIFFUSION_TIME)
            simulation.kinetic_energies.append(simulation.record()["kinetic_energy"])
        runs[treatment] = simulation
    return runs


def test_closed_box_passes_the_conductive_flux(boxes):
    record = boxes["mirror"].record()
    assert record["nusselt_bottom"] == pytest.approx(1.0, abs=0.005)
    assert record["nusselt_top"] == pytest.approx(record["nusselt_bottom"], abs=1e-3)
    assert boxes["insulating"].record()["nusselt_bottom"] < 0.975  # the defect this treatment removes


def test_plate_flux_is_flat_beyond_a_smoothing_length_of_the_corners(boxes):
    simulation = boxes["mirror"]
    centres, flux = plate_columns(simulation)
    h, width = simulation.smoothing_length, simulation.geometry.widths[0]
    away = (centres > h) & (centres < width - h)
    assert np.max(np.abs(flux[away] / flux[away].mean() - 1.0)) < 0.01


def kinetic_energy_scale(simulation):
    """1/2 M (kappa / L)^2 [J per unit depth]: the kinetic energy of the fluid moving at kappa / L."""
    g, fluid = simulation.geometry, simulation.fluid
    return 0.5 * fluid.density * g.height * g.widths[0] * (fluid.diffusivity / g.height) ** 2


def test_rest_stays_at_rest(boxes):
    """No flow grows from rest: the kinetic energy after 0.2 diffusion times is below
    4e-7 of 1/2 M (kappa/L)^2, ten times the floor that the periodic conduction cell
    (cases/conduction.toml, L/dr 24) decays to from 1 % noise in one diffusion time
    (7e-18 J, docs/validation.md §1), and falling. With insulating side walls it is
    about 2e-5 of that scale and rising (a roll driven by the corners)."""
    early, late = boxes["mirror"].kinetic_energies
    assert late < 4e-7 * kinetic_energy_scale(boxes["mirror"])
    assert late < early
    early, late = boxes["insulating"].kinetic_energies
    assert late > 4e-6 * kinetic_energy_scale(boxes["insulating"])
    assert late > early


def test_image_conduction_conserves_energy_and_produces_entropy(boxes):
    """At rest every heat rate is conduction: in a randomly heated box the fluid's and the
    plates' T dS/dt sum to zero to round-off, and the total entropy rate is positive."""
    solver = boxes["mirror"].solver
    p = solver.particles
    fluid = p.get("kind") == FLUID
    entropy = p.get("entropy")
    entropy[fluid] *= 1.0 + 0.02 * np.random.default_rng(5).uniform(-1.0, 1.0, fluid.sum())
    p.set("velocity", 0.0)
    p.set("entropy", entropy)
    solver.refresh()
    temperature, rate = p.get("temperature"), p.get("entropy_rate")
    conducting = fluid | (p.get("kind") == ISOTHERMAL_WALL)
    heat = temperature[conducting] * rate[conducting]
    assert abs(heat.sum()) < 1e-12 * np.abs(heat).sum()
    assert rate[conducting].sum() > 0.0
