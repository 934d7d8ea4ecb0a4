"""Exact bookkeeping in a periodic box (docs/physics.md §2, §3).

* total momentum is conserved to round-off with dissipation on;
* the dissipative rates conserve energy pair by pair:
  sum_a v_a . F_a^visc + T_a dS_a/dt = 0 to round-off;
* total entropy never decreases;
* with dissipation off the energy error is bounded and second order in dt;
  with dissipation on it is second order as well (rates at predicted v*, S*).
"""

import numpy as np
import pytest

from rbcsph.setup.boxes import box_length, periodic_box
from rbcsph.fluids.eos import IsobaricEOS, LinearLaw
from rbcsph.build.simulation import time_step_limits
from rbcsph.config.schema import Numerics
from rbcsph.physics.options import PhysicsOptions
from rbcsph.fluids.transport import ConstantTransport, TabulatedTransport

CELLS = (32, 16)  # hexagonal lattice cells: 1024 particles, dr = 1 m
LENGTH = box_length("hexagonal", CELLS, 1.0)


def power_law_transport():
    """mu, lambda ~ T^0.7 (a gas) over the box's temperature range."""
    temperature = np.linspace(0.8, 1.2, 41)
    return TabulatedTransport(temperature, 0.02 * temperature**0.7, 0.02 * temperature**0.7)


def disturbed_box(amplitude, dt=None, dissipation=True, pressure_force=True, jitter=0.05, seed=3, transport=None,
                  core=False):
    """A fluid with smooth velocity and temperature waves (Mach ~ amplitude) on a
    lattice jittered by ``jitter`` dr; c = 1 m/s, nu = kappa = 0.02 m^2/s."""
    eos = IsobaricEOS(
        LinearLaw(density=1.0, expansion=0.05, heat_capacity=1.0, reference_temperature=1.0),
        pressure=1.0,
        sound_speed=1.0,
    )
    k = 2 * np.pi / LENGTH

    def velocity(x):
        v = np.zeros_like(x)
        v[:, 0] = amplitude * np.sin(k[1] * x[:, 1])
        v[:, 1] = amplitude * np.cos(2 * k[0] * x[:, 0])
        return v

    return periodic_box(
        eos,
        transport or ConstantTransport(0.02, 0.02),
        CELLS,
        1.0,
        temperature=lambda x: 1.0 + 0.1 * np.sin(k[0] * x[:, 0]),
        velocity=velocity,
        jitter_fraction=jitter,
        seed=seed,
        physics=PhysicsOptions.bare(
            2,
            viscosity=dissipation,
            conduction="pairwise" if dissipation else "off",
            background_pressure=0.05,
            pressure_force=pressure_force,
            # The repulsive core between fluid particles; 0.8 dr reaches the closest
            # pairs of a lattice jittered by 0.15 dr.
            lennard_jones_strength=0.02 if core else 0.0,
            lennard_jones_radius=0.8 if core else 0.0,
            lennard_jones_fluid=core,
            particle_spacing=1.0,
        ),
        time_step=time_step_limits(Numerics(dt=dt)),
    )


def energy_error(solver, steps, every=10):
    """Total energy minus its initial value, sampled every ``every`` steps."""
    start = solver.totals()["total_energy"]
    errors = []
    for _ in range(steps // every):
        solver.run(steps=every)
        errors.append(solver.totals()["total_energy"] - start)
    return np.asarray(errors)


def test_momentum_and_entropy_with_dissipation():
    solver = disturbed_box(0.05)
    mass, velocity = solver.get("mass"), solver.get("velocity")
    scale = np.sum(mass[:, None] * np.abs(velocity))
    before = solver.totals()
    entropy = [before["entropy"]]
    for _ in range(40):
        solver.run(steps=5)
        entropy.append(solver.totals()["entropy"])
    after = solver.totals()
    for axis in "xy":
        assert abs(after[f"momentum_{axis}"] - before[f"momentum_{axis}"]) < 1e-13 * scale
    production = np.diff(entropy)
    assert np.all(production > 0.0), f"entropy decreased: min step change {production.min():.3e} J/K"
    assert after["mass"] == pytest.approx(before["mass"], rel=1e-14)


@pytest.mark.parametrize("transport", ["constant", "power_law"])
def test_dissipative_rates_conserve_energy_pair_by_pair(transport):
    """With the pressure force off, m a = F_visc: sum v.F_visc + T dS/dt = 0, also
    with temperature-dependent mu(T), lambda(T) (pair means keep it antisymmetric)."""
    solver = disturbed_box(0.05, pressure_force=False, transport=power_law_transport() if transport == "power_law" else None)
    if transport == "power_law":
        assert np.ptp(solver.get("conductivity")) > 0.01 * solver.get("conductivity").mean()
    power = solver.get("mass")[:, None] * solver.get("velocity") * solver.get("acceleration")
    heating = solver.get("temperature") * solver.get("entropy_rate")
    residual = power.sum() + heating.sum()
    scale = np.abs(power).sum() + np.abs(heating).sum()
    assert abs(residual) < 1e-12 * scale, f"residual {residual:.3e} of {scale:.3e}"
    assert power.sum() < 0.0  # viscosity removes kinetic energy ...
    assert solver.get("entropy_rate").sum() > 0.0  # ... and produces entropy


def test_energy_without_dissipation_is_bounded_and_second_order():
    solver = disturbed_box(0.005, dt=0.2, dissipation=False, jitter=0.0)
    kinetic = solver.totals()["kinetic_energy"]
    coarse = energy_error(solver, 2000)
    fine = energy_error(disturbed_box(0.005, dt=0.1, dissipation=False, jitter=0.0), 4000)
    assert np.abs(coarse).max() < 1e-3 * kinetic
    # Bounded: the error of the second 1000 steps is no larger than of the first.
    first, second = np.abs(coarse[:100]).max(), np.abs(coarse[100:]).max()
    assert second < 1.3 * first, f"energy error grows: {first:.3e} -> {second:.3e}"
    ratio = np.abs(coarse).max() / np.abs(fine).max()
    assert ratio == pytest.approx(4.0, rel=0.1), f"dt-halving ratio {ratio:.3f}"


def test_energy_with_dissipation_converges_with_dt():
    coarse = energy_error(disturbed_box(0.05, dt=0.2), 500)
    fine = energy_error(disturbed_box(0.05, dt=0.1), 1000)
    ratio = np.abs(coarse).max() / np.abs(fine).max()
    assert ratio == pytest.approx(4.0, rel=0.15), f"dt-halving ratio {ratio:.3f}"


def test_repulsive_core_conserves_momentum_and_energy():
    """The Lennard-Jones core between fluid particles is a pair potential: momentum
    exact, and the energy (its potential included) bounded and second order in dt."""
    solver = disturbed_box(0.005, dt=0.2, dissipation=False, jitter=0.15, core=True)
    core = solver.physics.energy_terms()[:, 3].sum()
    assert core > 1e-3 * solver.totals()["kinetic_energy"]  # the core acts on this box
    before = solver.totals()
    coarse = energy_error(solver, 1000)
    after = solver.totals()
    scale = np.sum(solver.get("mass")[:, None] * np.abs(solver.get("velocity")))
    for axis in "xy":
        assert abs(after[f"momentum_{axis}"] - before[f"momentum_{axis}"]) < 1e-13 * scale
    assert np.abs(coarse).max() < 0.05 * core
    fine = energy_error(disturbed_box(0.005, dt=0.1, dissipation=False, jitter=0.15, core=True), 2000)
    ratio = np.abs(coarse).max() / np.abs(fine).max()
    # Measured 3.53 (the stiff core keeps it below the asymptotic 4); a potential
    # missing from the energy, or counted twice, leaves an O(1) error: ratio ~1.
    assert 3.0 < ratio < 5.0, f"dt-halving ratio {ratio:.3f}"
