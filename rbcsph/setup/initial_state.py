"""The initial state of a convection cell: conduction, hydrostatic balance, settling, perturbation.

The set-up physics (docs/physics.md §5): the conduction temperature profile,
hydrostatic pressure and density from the EOS, equal masses packed so that the
summed density follows that profile, an optional damped settling run that lets
the particles find the discrete equilibrium, then the seeded perturbation.
Nothing here reads a case: :mod:`rbcsph.build` passes the numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rbcsph.sph.particles import FLUID


@dataclass(frozen=True)
class Plates:
    """The plate temperatures [K] and the cell height [m] of the conduction profile."""

    t_hot: float
    t_cold: float
    height: float

    def conduction_temperature(self, z: np.ndarray) -> np.ndarray:
        """The conductive profile T_hot - dT z / L, held at the plate values beyond them."""
        return np.clip(self.t_hot - (self.t_hot - self.t_cold) * z / self.height, self.t_cold, self.t_hot)


def hydrostatic_profile(fluid, plates: Plates, z: np.ndarray, iterations: int = 30):
    """Pressure and density of the conductive state in hydrostatic balance.

    dp/dz = -rho(p, s(z)) g with p = p_ref at mid-height, solved by fixed-point
    iteration on a fine grid (the contraction factor is g L / c^2 << 1).
    Returns (grid, pressure, density) on a grid spanning ``z``.
    """
    eos, height = fluid.eos, plates.height
    grid = np.linspace(min(z.min(), 0.0), max(z.max(), height), 4001)
    temperature = plates.conduction_temperature(grid)
    density = np.full_like(grid, fluid.density)
    for _ in range(iterations):
        entropy = eos.entropy(density, temperature)
        column = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(grid))])
        mid = np.interp(0.5 * height, grid, column)
        pressure = fluid.reference_pressure - fluid.gravity * (column - mid)
        new_density = eos.density(pressure, entropy)
        change = np.max(np.abs(new_density - density) / density)
        density = new_density
        if change < 1e-14:
            break
    return grid, pressure, density


@dataclass(frozen=True)
class HydrostaticState:
    """Particle arrays of the packed conduction state and its hydrostatic profile.

    ``particles`` holds creation-order arrays for :class:`rbcsph.sph.solver.Solver`;
    ``reference_pressure`` the coefficients of the cubic fit p_ref(z) the pressure
    force subtracts; ``grid`` and ``density_profile`` the profile that
    :meth:`Solver.adjust_masses` matches.
    """

    particles: dict
    reference_pressure: tuple
    grid: np.ndarray
    density_profile: np.ndarray

    def density_at(self, x: np.ndarray) -> np.ndarray:
        return np.interp(x[:, -1], self.grid, self.density_profile)


def hydrostatic_particles(fluid, plates: Plates, position, kind, plate, wall_normals, particle_volume) -> HydrostaticState:
    """Particles of equal mass, packed so that the summed density follows the hydrostatic profile.

    Equal masses matter: with masses proportional to the local density, a
    particle displaced upwards carries a mass excess that SPH smooths out of
    its density but not out of its weight, a spurious stable stratification
    of order (g L / c^2) g / L that suppresses convection at Ra = 1e4 when
    g L / c^2 ~ alpha dT (docs/method.md). So the lattice is stretched along z
    instead: plane zeta of the uniform lattice goes to the height whose mass
    coordinate int_0^z rho dz' / rho_mean equals zeta.
    """
    height = plates.height
    grid, pressure_grid, density_grid = hydrostatic_profile(fluid, plates, position[:, -1])
    column = np.concatenate([[0.0], np.cumsum(0.5 * (density_grid[1:] + density_grid[:-1]) * np.diff(grid))])
    column -= np.interp(0.0, grid, column)
    mean_density = np.interp(height, grid, column) / height
    position[:, -1] = np.interp(position[:, -1], column / mean_density, grid)  # zeta -> z
    z = position[:, -1]
    temperature = plates.conduction_temperature(z)
    temperature[plate < 0] = plates.t_hot
    temperature[plate > 0] = plates.t_cold
    pressure = np.interp(z, grid, pressure_grid)
    density = np.interp(z, grid, density_grid)
    walls = kind != FLUID
    # Walls: density of their own (fixed) temperature at the hydrostatic pressure.
    entropy_walls = fluid.eos.entropy(density[walls], temperature[walls])
    density[walls] = fluid.eos.density(pressure[walls], entropy_walls)
    particles = {
        "position": position,
        "kind": kind,
        "mass": mean_density * particle_volume,
        "temperature": temperature,
        "density": density,
        "pressure": pressure,
        **wall_normals,
    }
    # The force's reference pressure: a cubic fit of this same hydrostatic profile.
    reference = tuple(np.polynomial.polynomial.polyfit(grid, pressure_grid, 3))
    return HydrostaticState(particles, reference, grid, density_grid)


def settle(solver, fluid, plates: Plates, settle_time: float) -> None:
    """Damped run of ``settle_time`` acoustic times L/c, then back to rest in the conduction state.

    The lattice in the hydrostatic state is not exactly the discrete
    equilibrium (the SPH pressure gradient differs from the continuum one by
    ~1 % inside and up to ~20 % of g in the rows next to a plate); a few
    damped acoustic times let the particles shift the ~1e-3 spacing that
    balances it, so that a fluid without a temperature difference stays at rest.
    """
    acoustic_time = plates.height / fluid.sound_speed
    duration = settle_time * acoustic_time
    if not duration > 0:
        return
    damping_time = acoustic_time / math.pi  # the slowest acoustic mode, critically damped
    while solver.time < duration:
        solver.step()
        solver.particles.set("velocity", solver.particles.get("velocity") * math.exp(-solver.dt / damping_time))
    reset_thermal_state(solver, fluid, plates)


def reset_thermal_state(solver, fluid, plates: Plates, perturbation: np.ndarray | None = None) -> None:
    """Rest, conduction profile (+ perturbation) at the current positions, clock at 0."""
    p = solver.particles
    fluid_mask = p.get("kind") == FLUID
    temperature = plates.conduction_temperature(p.get("position")[:, -1])
    if perturbation is not None:
        temperature = temperature + perturbation
    entropy = p.get("entropy")
    specific = fluid.eos.entropy(p.get("density")[fluid_mask], temperature[fluid_mask])
    entropy[fluid_mask] = specific * p.get("mass")[fluid_mask]
    entropy[~fluid_mask] = 0.0  # plates start with no absorbed heat
    p.set("entropy", entropy)
    p.set("velocity", 0.0)
    solver.time, solver.step_count = 0.0, 0
    solver.refresh()


@dataclass(frozen=True)
class Perturbation:
    """The seeded temperature perturbation: ``kind`` "none", "random" (uniform noise, seeded by
    particle identity) or "mode" (cos(k x) sin(pi z / L)); ``amplitude`` in K, ``wavenumber`` in 1/m."""

    kind: str
    amplitude: float
    wavenumber: float
    seed: int

    def field(self, position: np.ndarray, identity: np.ndarray, height: float) -> np.ndarray:
        count = position.shape[0]
        if self.kind == "none" or self.amplitude == 0.0:
            return np.zeros(count)
        if self.kind == "random":
            noise = np.random.default_rng(self.seed).uniform(-1.0, 1.0, count)
            return self.amplitude * noise[identity]  # seeded by identity, not by order
        return self.amplitude * np.cos(self.wavenumber * position[:, 0]) * np.sin(np.pi * position[:, -1] / height)


def perturb(solver, fluid, plates: Plates, perturbation: Perturbation) -> None:
    """Start from rest in the conduction state plus ``perturbation``."""
    p = solver.particles
    reset_thermal_state(solver, fluid, plates, perturbation.field(p.get("position"), p.get("identity"), plates.height))
