"""Convection diagnostics from the solver state (docs/physics.md §7).

All reductions are NumPy sums over arrays in a fixed particle order, so a
record is bitwise reproducible for the same state.

Nusselt numbers:
    Nu_bottom = Q_bottom L / (lambda dT A),   Q_bottom = -sum_plate T_w dS_w/dt,
    Nu_top    = Q_top L / (lambda dT A),      Q_top    = +sum_plate T_w dS_w/dt,
    Nu_volume = 1 + <v_z (T - <T>)> / (kappa dT / L),
the smallest particle distance over dr (pairing, clumping),
and the centre temperature (mean of the slab |z - L/2| < L/20), which in a
non-Oberbeck-Boussinesq fluid departs from the plates' mean (T_hot + T_cold)/2,
with lambda and kappa the fluid's at the mean temperature and A the plate area
(per unit depth in 2-D). There is no normalisation by a measured static flux:
conductivity errors of the discretisation show up in Nu.
"""

from __future__ import annotations

import numpy as np

from rbcsph.sph.particles import FLUID, ISOTHERMAL_WALL

COLUMNS = (
    "step",
    "time",
    "dt",
    "kinetic_energy",
    "internal_energy",
    "potential_energy",
    "wall_energy",
    "total_energy",
    "entropy",
    "heat_from_bottom",
    "heat_to_top",
    "nusselt_bottom",
    "nusselt_top",
    "nusselt_volume",
    "centre_temperature",
    "reynolds",
    "mach_max",
    "max_speed",
    "min_pair_distance",
    "escaped",
)


class CellDiagnostics:
    """Computes one diagnostics record of a convection cell.

    Parameters
    ----------
    solver : rbcsph.sph.solver.Solver
    fluid : rbcsph.fluids.model.FluidModel
    geometry : rbcsph.setup.convection_cell.CellGeometry
    plate : (N,) int array in creation order, -1 bottom plate, +1 top, 0 else
    """

    def __init__(self, solver, fluid, geometry, plate):
        self.solver = solver
        self.fluid = fluid
        self.geometry = geometry
        self.plate_by_identity = np.asarray(plate)
        conductive = fluid.conductivity * fluid.temperature_difference * geometry.plate_area / geometry.height
        self.conductive_heat_rate = conductive if conductive > 0 else np.nan

    def escaped(self, position: np.ndarray, kind: np.ndarray) -> np.ndarray:
        """Mask of fluid particles that left the fluid region (never removed: reported).

        A particle counts once it is more than half a lattice spacing beyond a wall
        surface, i.e. as deep as the first wall layer.
        """
        g = self.geometry
        tolerance = 0.5 * np.asarray(g.spacings)
        outside = (position[:, -1] < -tolerance[-1]) | (position[:, -1] > g.height + tolerance[-1])
        if not g.periodic:
            for d in range(g.dim - 1):
                outside |= (position[:, d] < -tolerance[d]) | (position[:, d] > g.widths[d] + tolerance[d])
        return outside & (kind == FLUID)

    #: The fields a record reads, in one launch (rbcsph.sph.particles.ParticleSet.get_many).
    FIELDS = ("identity", "entropy_rate", "density", "position", "sound_speed")

    def record(self) -> dict:
        s = self.solver
        f = s.particles.get_many(s.TOTALS_FIELDS + self.FIELDS)
        totals = s.totals(f)
        kind = f["kind"]
        plate = self.plate_by_identity[f["identity"]]
        fluid = kind == FLUID
        temperature = f["temperature"]
        heat_rate = temperature * f["entropy_rate"]  # T dS/dt [W], heat received
        heat_from_bottom = -float(np.sum(heat_rate[(plate < 0) & (kind == ISOTHERMAL_WALL)]))
        heat_to_top = float(np.sum(heat_rate[(plate > 0) & (kind == ISOTHERMAL_WALL)]))
        velocity = f["velocity"][fluid]
        volume = (f["mass"] / f["density"])[fluid]
        t_fluid = temperature[fluid]
        t_mean = np.sum(volume * t_fluid) / np.sum(volume)
        convective = np.sum(volume * velocity[:, -1] * (t_fluid - t_mean)) / np.sum(volume)
        scale = self.fluid.diffusivity * self.fluid.temperature_difference / self.geometry.height
        # Mean T of the mid-height slab |z - L/2| < L/20 (non-Boussinesq centre shift).
        z = f["position"][fluid, -1]
        centre = np.abs(z - 0.5 * self.geometry.height) < 0.05 * self.geometry.height
        centre_temperature = float(np.sum(volume[centre] * t_fluid[centre]) / np.sum(volume[centre])) if centre.any() else np.nan
        speed = np.sqrt(np.sum(velocity * velocity, axis=1))
        u_rms = np.sqrt(np.sum(volume * speed**2) / np.sum(volume))
        max_sound = float(np.max(f["sound_speed"][fluid]))
        return {
            "step": s.step_count,
            "time": float(s.time),
            "dt": float(s.dt),
            "kinetic_energy": totals["kinetic_energy"],
            "internal_energy": totals["internal_energy"],
            "potential_energy": totals["potential_energy"],
            "wall_energy": totals["wall_energy"],
            "total_energy": totals["total_energy"],
            "entropy": totals["entropy"],
            "heat_from_bottom": heat_from_bottom,
            "heat_to_top": heat_to_top,
            "nusselt_bottom": heat_from_bottom / self.conductive_heat_rate,
            "nusselt_top": heat_to_top / self.conductive_heat_rate,
            "nusselt_volume": 1.0 + convective / scale if scale > 0 else np.nan,
            "centre_temperature": centre_temperature,
            "reynolds": u_rms * self.geometry.height / self.fluid.kinematic_viscosity,
            "mach_max": float(speed.max()) / max_sound,
            "max_speed": float(speed.max()),
            "min_pair_distance": s.physics.closest_pair_distance() / self.geometry.spacing,
            "escaped": int(np.count_nonzero(self.escaped(f["position"], kind))),
        }

    def plate_heat(self) -> dict:
        """Heat absorbed by each plate since the start [J]: T_w (S_w - S_w(0))."""
        p = self.solver.particles
        plate = self.plate_by_identity[p.get("identity")]
        absorbed = p.get("temperature") * p.get("entropy")
        walls = p.get("kind") == ISOTHERMAL_WALL
        return {
            "bottom": float(np.sum(absorbed[walls & (plate < 0)])),
            "top": float(np.sum(absorbed[walls & (plate > 0)])),
        }


def profile(solver, height: float, bins: int) -> tuple[np.ndarray, np.ndarray]:
    """Horizontally averaged fluid temperature in ``bins`` slabs of the height."""
    p = solver.particles
    fluid = p.get("kind") == FLUID
    return slab_means(p.get("position")[fluid, -1], p.get("temperature")[fluid], height, bins)


def slab_means(heights: np.ndarray, values: np.ndarray, height: float, bins: int) -> tuple[np.ndarray, np.ndarray]:
    """Slab centres and the mean of ``values`` in ``bins`` horizontal slabs of [0, height]."""
    edges = np.linspace(0.0, height, bins + 1)
    index = np.clip(np.digitize(heights, edges) - 1, 0, bins - 1)
    sums = np.bincount(index, weights=values, minlength=bins)
    counts = np.bincount(index, minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        return 0.5 * (edges[1:] + edges[:-1]), sums / counts
