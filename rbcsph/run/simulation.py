"""A Rayleigh-Benard run described by a case: set-up, time loop, outputs.

    sim = Simulation(load_case("cases/quickstart.toml"), output="runs/quick")
    summary = sim.run()

Set-up (physics.md §5): the conduction temperature profile, hydrostatic
pressure and density from the EOS, masses matched to that density, an
optional damped settling run that lets the particles find the discrete
equilibrium, then the seeded perturbation. The loop records diagnostics every
``output.diagnostics_every`` steps and checkpoints every output interval;
a resumed run continues bitwise like an uninterrupted one.
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path

import numpy as np

from rbcsph import __version__
from rbcsph.setup.convection_cell import lattice_points, make_geometry
from rbcsph.run.diagnostics import COLUMNS, CellDiagnostics
from rbcsph.fluids.model import build_fluid
from rbcsph.run.health import RunFailure, check_escapes, check_state, escape_message
from rbcsph.sph.integrator import TimeStepLimits
from rbcsph.output.files import CHECKPOINT, DIAGNOSTICS, SUMMARY, DiagnosticsLog, load_checkpoint, save_checkpoint, write_json
from rbcsph.sph.particles import FLUID
from rbcsph.physics.passes import PhysicsOptions
from rbcsph.sph.solver import Solver, SolverSettings

log = logging.getLogger(__name__)

DEFAULT_LATTICE = {2: "hexagonal", 3: "bcc"}


def _git_commit() -> str | None:
    """The commit of the rbcsph checkout, if it is one (for tracing results)."""
    import subprocess

    try:
        done = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                              text=True, timeout=10, check=False)  # fmt: skip
        return done.stdout.strip() or None if done.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


#: Smallest pair distance over dr below which a run is reported as clumped: two
#: particles that close have lost the kernel's repulsion (W'(0) = 0) and may stick.
CLUMPING_LIMIT = 0.1
#: Automatic Lennard-Jones strength D / c^2 (Monaghan's 5 g H for a dam break is
#: ~0.025 c^2 at his c^2 = 200 g H).
LENNARD_JONES_STRENGTH_OVER_C2 = 0.025


def clumping_warning(closest: float | None) -> str | None:
    """The summary's warning when the smallest pair distance (over dr) fell below CLUMPING_LIMIT."""
    if closest is None or not closest < CLUMPING_LIMIT:
        return None
    return (f"particles clumped: the smallest pair distance reached {closest:.2g} dr (< {CLUMPING_LIMIT} dr; "
            f"tensile instability where the pressure is negative): check numerics.artificial_pressure and "
            f"numerics.lennard_jones (the repulsive core), or raise the resolution")  # fmt: skip


class Simulation:
    """One convection run.

    Parameters
    ----------
    case : rbcsph.config.case.Case
    output : path, optional
        Output folder (default: the case's ``output.directory``); None and
        ``write=False`` keeps everything in memory.
    write : bool
        Write diagnostics, checkpoints and the summary.
    initialise : bool
        Settle and perturb (False when a checkpoint will be loaded).
    """

    def __init__(self, case, output=None, write: bool = True, initialise: bool = True):
        self.case = case
        self.fluid = build_fluid(case)
        self.output = Path(output if output is not None else case.output.directory)
        self.write = write
        res = case.resolution
        lattice = DEFAULT_LATTICE[case.dim] if res.lattice == "auto" else res.lattice
        ratios = (case.cell.aspect_ratio,) if case.dim == 2 else (case.cell.aspect_ratio, case.cell.depth_ratio)
        nominal_h = res.smoothing_ratio * case.cell.height / res.particles_per_height
        self.geometry = make_geometry(case.dim, case.cell.height, ratios, case.cell.sides == "periodic",
                                      res.particles_per_height, lattice, 2.0 * nominal_h, res.wall_layers)  # fmt: skip
        self._check_resolution(2.0 * res.smoothing_ratio * self.geometry.spacing)
        self.smoothing_length = res.smoothing_ratio * self.geometry.spacing
        self.solver, self.plate = self._build_solver()
        self.diagnostics = CellDiagnostics(self.solver, self.fluid, self.geometry, self.plate)
        self.wall_seconds = 0.0
        self.status = "created"
        self.first_escape = None  # the first diagnostics row that counted an escape (run.on_escape = "warn")
        #: Called as ``writer(simulation)`` at t = 0 and at every output interval
        #: (e.g. :class:`rbcsph.output.vtu.ParticleWriter`).
        self.writers = []
        if initialise:
            self._settle()
            self._perturb()

    def __repr__(self):
        return f"Simulation({self.case.name!r}, {self.solver!r})"

    # -- set-up -----------------------------------------------------------------------------
    def _check_resolution(self, support: float) -> None:
        """A periodic cell must span three kernel supports (the cell list needs it)."""
        from rbcsph.fluids.model import FluidError

        g = self.geometry
        if g.periodic:
            for width, key in zip(g.widths, ("cell.aspect_ratio", "cell.depth_ratio")):
                if width < 3.0 * support:
                    raise FluidError(key, f"the periodic width {width:.4g} m is less than three kernel supports "
                                     f"({3 * support:.4g} m): widen the cell or raise resolution.particles_per_height")  # fmt: skip

    def _settings(self, reference_pressure: tuple) -> SolverSettings:
        c, n, g = self.case, self.case.numerics, self.geometry
        periodic = (g.periodic,) * (c.dim - 1) + (False,)
        gravity = (0.0,) * (c.dim - 1) + (-self.fluid.gravity,)
        physics = PhysicsOptions(gravity=gravity, background_pressure=self.fluid.background_pressure,
                                 conduction=n.conduction, viscosity=n.viscosity,
                                 wall_min_distance=0.25 * min(g.spacings),
                                 reference_pressure=reference_pressure,
                                 particle_spacing=g.spacing,
                                 artificial_pressure=n.artificial_pressure,
                                 artificial_pressure_exponent=n.artificial_pressure_exponent,
                                 lennard_jones_strength=self._lennard_jones_strength(),
                                 lennard_jones_radius=n.lennard_jones_range * g.spacing,
                                 lennard_jones_wall_radius=(n.lennard_jones_wall_range or 0.0) * g.spacing,
                                 lennard_jones_fluid=n.lennard_jones_pairs == "all",
                                 wall_surfaces=self._wall_surfaces(),
                                 surface_barrier_radius=n.surface_barrier_range * g.spacing,
                                 side_wall_heat=n.side_wall_heat)  # fmt: skip
        limits = TimeStepLimits(cfl=n.cfl, viscous=n.viscous_number, heat=n.heat_number, force=n.force_number,
                                fixed_dt=n.dt)  # fmt: skip
        return SolverSettings(c.dim, self.smoothing_length, g.lower, g.upper, periodic, physics, limits)

    def _wall_surfaces(self) -> tuple:
        """(axis, coordinate, side) of the plates' and side walls' surfaces (side +1: the
        fluid lies at larger coordinates)."""
        g = self.geometry
        surfaces = [(g.dim - 1, 0.0, 1.0), (g.dim - 1, g.height, -1.0)]
        if not g.periodic:
            for d, width in enumerate(g.widths):
                surfaces += [(d, 0.0, 1.0), (d, float(width), -1.0)]
        return tuple(surfaces)

    def _lennard_jones_strength(self) -> float:
        """D of the Lennard-Jones core and wall barrier: given, or
        LENNARD_JONES_STRENGTH_OVER_C2 c^2."""
        n = self.case.numerics
        if not n.lennard_jones:
            return 0.0
        return n.lennard_jones_strength or LENNARD_JONES_STRENGTH_OVER_C2 * self.fluid.sound_speed**2

    def conduction_temperature(self, z: np.ndarray) -> np.ndarray:
        """The conductive profile T_hot - dT z / L, held at the plate values beyond them."""
        t_hot, t_cold = self.case.plates.t_hot, self.case.plates.t_cold
        return np.clip(t_hot - (t_hot - t_cold) * z / self.geometry.height, t_cold, t_hot)

    def hydrostatic_profile(self, z: np.ndarray, iterations: int = 30):
        """Pressure and density of the conductive state in hydrostatic balance.

        dp/dz = -rho(p, s(z)) g with p = p_ref at mid-height, solved by fixed-point
        iteration on a fine grid (the contraction factor is g L / c^2 << 1).
        Returns (grid, pressure, density) on a grid spanning ``z``.
        """
        eos, fluid = self.fluid.eos, self.fluid
        grid = np.linspace(min(z.min(), 0.0), max(z.max(), self.geometry.height), 4001)
        temperature = self.conduction_temperature(grid)
        density = np.full_like(grid, fluid.density)
        for _ in range(iterations):
            entropy = eos.entropy(density, temperature)
            column = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(grid))])
            mid = np.interp(0.5 * self.geometry.height, grid, column)
            pressure = fluid.reference_pressure - fluid.gravity * (column - mid)
            new_density = eos.density(pressure, entropy)
            change = np.max(np.abs(new_density - density) / density)
            density = new_density
            if change < 1e-14:
                break
        return grid, pressure, density

    def _build_solver(self):
        """Particles of equal mass, packed so that the summed density follows the
        hydrostatic profile.

        Equal masses matter: with masses proportional to the local density, a
        particle displaced upwards carries a mass excess that SPH smooths out of
        its density but not out of its weight, a spurious stable stratification
        of order (g L / c^2) g / L that (measured) suppresses convection at
        Ra = 1e4 when g L / c^2 ~ alpha dT. So the lattice is stretched along z
        instead: plane zeta of the uniform lattice goes to the height whose mass
        coordinate int_0^z rho dz' / rho_mean equals zeta.
        """
        position, kind, plate, wall_normals = lattice_points(self.geometry)
        grid, pressure_grid, density_grid = self.hydrostatic_profile(position[:, -1])
        column = np.concatenate([[0.0], np.cumsum(0.5 * (density_grid[1:] + density_grid[:-1]) * np.diff(grid))])
        column -= np.interp(0.0, grid, column)
        mean_density = np.interp(self.geometry.height, grid, column) / self.geometry.height
        position[:, -1] = np.interp(position[:, -1], column / mean_density, grid)  # zeta -> z
        z = position[:, -1]
        temperature = self.conduction_temperature(z)
        temperature[plate < 0] = self.case.plates.t_hot
        temperature[plate > 0] = self.case.plates.t_cold
        pressure = np.interp(z, grid, pressure_grid)
        density = np.interp(z, grid, density_grid)
        walls = kind != FLUID
        # Walls: density of their own (fixed) temperature at the hydrostatic pressure.
        entropy_walls = self.fluid.eos.entropy(density[walls], temperature[walls])
        density[walls] = self.fluid.eos.density(pressure[walls], entropy_walls)
        particles = {
            "position": position,
            "kind": kind,
            "mass": mean_density * self.geometry.particle_volume,
            "temperature": temperature,
            "density": density,
            "pressure": pressure,
            **wall_normals,
        }
        # The force's reference pressure: a cubic fit of this same hydrostatic profile.
        reference = tuple(np.polynomial.polynomial.polyfit(grid, pressure_grid, 3))
        solver = Solver(self._settings(reference), self.fluid.eos, self.fluid.transport, particles)
        solver.adjust_masses(lambda x: np.interp(x[:, -1], grid, density_grid), uniform=True)
        return solver, plate

    def _settle(self) -> None:
        """Damped run of ``initial.settle_time`` acoustic times L/c, then back to rest.

        The lattice in the hydrostatic state is not exactly the discrete
        equilibrium (the SPH pressure gradient differs from the continuum one by
        ~1 % inside and up to ~20 % of g in the rows next to a plate); a few
        damped acoustic times let the particles shift the ~1e-3 spacing that
        balances it, so that a fluid without a temperature difference stays at rest.
        """
        acoustic_time = self.geometry.height / self.fluid.sound_speed
        duration = self.case.initial.settle_time * acoustic_time
        if not duration > 0:
            return
        s = self.solver
        damping_time = acoustic_time / math.pi  # the slowest acoustic mode, critically damped
        while s.time < duration:
            s.step()
            s.particles.set("velocity", s.particles.get("velocity") * math.exp(-s.dt / damping_time))
        self._reset_thermal_state()

    def _reset_thermal_state(self, perturbation: np.ndarray | None = None) -> None:
        """Rest, conduction profile (+ perturbation) at the current positions, clock at 0."""
        s, p = self.solver, self.solver.particles
        fluid = p.get("kind") == FLUID
        z = p.get("position")[:, -1]
        temperature = self.conduction_temperature(z)
        if perturbation is not None:
            temperature = temperature + perturbation
        entropy = p.get("entropy")
        specific = self.fluid.eos.entropy(p.get("density")[fluid], temperature[fluid])
        entropy[fluid] = specific * p.get("mass")[fluid]
        entropy[~fluid] = 0.0  # plates start with no absorbed heat
        p.set("entropy", entropy)
        p.set("velocity", 0.0)
        s.time, s.step_count = 0.0, 0
        s.refresh()

    def _perturb(self) -> None:
        init = self.case.initial
        p = self.solver.particles
        x = p.get("position")
        amplitude = init.amplitude * self.fluid.temperature_difference
        if init.perturbation == "none" or amplitude == 0.0:
            perturbation = np.zeros(p.count)
        elif init.perturbation == "random":
            rng = np.random.default_rng(self.case.run.seed)
            noise = rng.uniform(-1.0, 1.0, p.count)
            perturbation = amplitude * noise[p.get("identity")]  # seeded by identity, not by order
        else:
            k = init.wavenumber / self.geometry.height
            perturbation = amplitude * np.cos(k * x[:, 0]) * np.sin(np.pi * x[:, -1] / self.geometry.height)
        self._reset_thermal_state(perturbation)

    # -- information --------------------------------------------------------------------------
    def info(self) -> dict:
        """Particle counts, dimensionless numbers, time scales, dt and cost estimate."""
        kind = self.solver.particles.get("kind")
        fluid = self.fluid
        dt, constraint = self.solver.dt, self.solver.dt_constraint
        steps = math.ceil(self.case.run.t_end / dt)
        if self.case.run.max_steps is not None:
            steps = min(steps, self.case.run.max_steps)
        n = int(kind.size)
        speed_estimate = 0.3 * fluid.free_fall_velocity  # |v|max ~ 0.3 U_ff (physics.md §4)
        info = {
            "case": self.case.name,
            "dim": self.case.dim,
            "particles": n,
            "fluid_particles": int(np.sum(kind == FLUID)),
            "wall_particles": int(np.sum(kind != FLUID)),
            "aspect_ratio": self.case.cell.aspect_ratio,
            "spacing": self.geometry.spacing,
            "smoothing_length": self.smoothing_length,
            **fluid.summary(),
            "expected_mach": speed_estimate / fluid.sound_speed,
            "compression": fluid.gravity * self.geometry.height / fluid.sound_speed**2,
            "dt": dt,
            "dt_constraint": constraint,
            "steps": steps,
            # Measured on a 2-core machine (benchmarks/throughput.py, one thread):
            # ~0.9 us per particle-step in 2-D (35 neighbours), ~6 us in 3-D, plus
            # ~1.5 ms of launches, diagnostics and output per step.
            "estimated_wall_seconds": steps * (n * (0.9e-6 if self.case.dim == 2 else 6.0e-6) + 1.5e-3),
        }
        info["warnings"] = self.warnings(info)
        return info

    def warnings(self, info: dict) -> list[str]:
        """Legal but physically poor choices (physics.md §4 limits)."""
        found = []
        if info["expected_mach"] > 0.1:
            found.append(f"expected Mach {info['expected_mach']:.3f} > 0.1: raise numerics.sound_speed_factor")
        if info["compression"] > 0.05:
            found.append(f"hydrostatic compression g L / c^2 = {info['compression']:.3f} > 0.05: raise the sound speed")
        if info["dt_constraint"] not in ("acoustic", "fixed"):
            found.append(f"dt = {info['dt']:.3g} s is set by the {info['dt_constraint']} limit, not the acoustic one: "
                         f"diffusion, not sound, sets the cost of this run")  # fmt: skip
        rayleigh = info["rayleigh"]
        if rayleigh > 0 and math.isfinite(rayleigh):
            boundary_layer = 0.5 * self.geometry.height / max(1.0, 0.14 * rayleigh ** (2 / 7))  # L / (2 Nu)
            across = boundary_layer / self.geometry.spacing
            if across < 4:
                found.append(f"only {across:.1f} particles across the thermal boundary layer (< 4): raise resolution")
        return found

    # -- running ----------------------------------------------------------------------------------
    def record(self) -> dict:
        return self.diagnostics.record()

    def run(self, progress=None, stop=None) -> dict:
        """Advance to ``run.t_end`` (or ``run.max_steps``), writing outputs.

        ``progress(record)`` is called at each diagnostics record; ``stop()``
        returning True ends the run after the current step (interruptions).
        """
        from rbcsph.config.case import write_resolved

        case, s = self.case, self.solver
        resume_step = s.step_count if s.step_count > 0 else None
        log_file = None
        if self.write:
            self.output.mkdir(parents=True, exist_ok=True)
            write_resolved(case, self.output)
            log_file = DiagnosticsLog(self.output / DIAGNOSTICS, COLUMNS, resume_step=resume_step)
        interval = case.output.interval
        next_output = (math.floor(s.time / interval + 1e-9) + 1) * interval
        outputs = getattr(self, "_outputs", 0)
        self.status = "running"
        started = time.perf_counter()
        steps_at_start = s.step_count
        try:
            if resume_step is None:
                if log_file is not None:
                    log_file.append(self.record())
                check_state(self)  # a settling phase that blew up fails here, before any frame
                for writer in self.writers:
                    writer(self)
                if self.write:  # a last good state exists even if the first interval fails
                    self.save_checkpoint()
            while s.time < case.run.t_end * (1 - 1e-12):
                if case.run.max_steps is not None and s.step_count >= case.run.max_steps:
                    break
                if s.time + s.dt > case.run.t_end:
                    s.dt = case.run.t_end - s.time
                s.step()
                if s.step_count % case.output.diagnostics_every == 0:
                    row = self.record()
                    if log_file is not None:
                        log_file.append(row)
                    if progress is not None:
                        progress(row)
                    if row["escaped"]:
                        self._escaped(row)
                if s.time >= next_output * (1 - 1e-12):
                    outputs += 1
                    self._outputs = outputs
                    next_output += interval
                    check_state(self)  # raises RunFailure before anything of this state is kept
                    for writer in self.writers:
                        writer(self)
                    if self.write and outputs % case.output.checkpoint_every == 0:
                        self.save_checkpoint()
                if stop is not None and stop():
                    self.status = "interrupted"
                    break
            else:
                self.status = "completed"
            if self.status == "running":
                self.status = "completed"  # max_steps reached
        except Exception as error:
            # Keep the last good checkpoint; record why the run ended and, for a
            # blow-up, a frame of the failing state to look at.
            self.status = "failed"
            self._finish_timing(started, steps_at_start, log_file)
            if self.write:
                summary = self.summary()
                summary["error"] = f"{type(error).__name__}: {error}"
                if isinstance(error, RunFailure):
                    summary["failure"] = error.reason
                    summary["failure_frame"] = str(self._write_failure_frame())
                write_json(self.output / SUMMARY, summary)
            raise
        self._finish_timing(started, steps_at_start, log_file)
        if self.write:
            self.save_checkpoint()
        summary = self.summary()
        if self.write:
            write_json(self.output / SUMMARY, summary)
        return summary

    def _escaped(self, row: dict) -> None:
        """A diagnostics row counted fluid particles beyond a wall surface: fail the run, or
        (``run.on_escape = "warn"``) keep the first such row for the summary's warnings."""
        if self.case.run.on_escape == "fail":
            check_escapes(self)
        elif self.first_escape is None:
            self.first_escape = {"step": row["step"], "time": row["time"], "escaped": row["escaped"]}
            log.warning("%s", escape_message(self))

    def _write_failure_frame(self):
        """The failing state as ``failure.vtu`` (ParaView), beside the good frames."""
        from rbcsph.output.vtu import particle_mesh, _write_vtu

        p = self.solver.particles
        state = {name: self.solver.get(name) for name in ("position", "velocity", "temperature", "density",
                                                              "pressure", "entropy", "mass", "kind", "identity")}  # fmt: skip
        path = self.output / "failure.vtu"
        try:
            _write_vtu(path, particle_mesh(state, np.ones(p.count, dtype=bool), self.solver.time))
        except Exception as error:  # noqa: BLE001 - the report matters more than the frame
            log.warning("could not write %s: %s", path, error)
        return path

    def _finish_timing(self, started, steps_at_start, log_file) -> None:
        self._run_seconds = time.perf_counter() - started
        self.wall_seconds += self._run_seconds
        self._steps_this_run = self.solver.step_count - steps_at_start
        if log_file is not None:
            log_file.close()

    def summary(self) -> dict:
        import taichi as ti

        from rbcsph.output.files import read_diagnostics
        from rbcsph.config.runtime import current_settings

        case, info = self.case, self.fluid.summary()
        n = self.solver.particles.count
        steps = getattr(self, "_steps_this_run", self.solver.step_count)
        summary = {
            "status": self.status,
            "case": case.name,
            "rayleigh": info["rayleigh"],
            "prandtl": info["prandtl"],
            "property_contrasts": info["property_contrasts"],  # rho, mu, lambda, c_p: hot vs cold plate
            "aspect_ratio": case.cell.aspect_ratio,
            "dim": case.dim,
            "particles": n,
            "fluid_particles": self.diagnostics.solver.fluid_count,
            "steps": self.solver.step_count,
            "time": self.solver.time,
            "t_end": case.run.t_end,
            "wall_seconds": self.wall_seconds,
            "particle_steps_per_second": n * steps / self._run_seconds if getattr(self, "_run_seconds", 0) > 0 else None,
            "rbcsph_version": __version__,
            "taichi_version": ".".join(str(v) for v in ti.__version__),
        }
        settings = current_settings()
        if settings is not None:
            summary.update(arch=settings.arch, precision=settings.precision, threads=settings.threads)
        path = self.output / DIAGNOSTICS
        if self.write and path.exists():
            series = read_diagnostics(path)
            if series:
                start = case.run.t_end * (1.0 - case.output.average_window)
                window = series["time"] >= start
                summary["average_window_start"] = start
                for name in ("nusselt_bottom", "nusselt_top", "nusselt_volume", "reynolds"):
                    values = series[name][window]
                    summary[f"{name}_mean"] = float(np.mean(values)) if values.size else None
                if "centre_temperature" in series:
                    summary["non_boussinesq"] = self._non_boussinesq(series, window, summary)
                summary["escaped_max"] = int(np.max(series["escaped"]))
                if "min_pair_distance" in series:
                    summary["min_pair_distance_over_dr"] = float(np.min(series["min_pair_distance"]))
                summary["mach_max"] = float(np.max(series["mach_max"]))
        summary["warnings"] = self.warnings(self.info())
        if summary.get("escaped_max"):
            first = self.first_escape or {}
            summary["warnings"].append(
                f"fluid particles left the cell: up to {summary['escaped_max']} at once"
                + (f", first at step {first['step']} (t = {first['time']:.6g} s)" if first else "")
                + " (run.on_escape = 'warn')")  # fmt: skip
        clumped = clumping_warning(summary.get("min_pair_distance_over_dr"))
        if clumped:
            summary["warnings"].append(clumped)
        summary["git_commit"] = _git_commit()
        summary["case_resolved"] = case.to_dict()
        return summary

    def _non_boussinesq(self, series, window, summary) -> dict:
        """Centre temperature against the plates' mean and the thermal boundary
        layers from the slope at the plates: delta_bottom = (T_hot - T_c) L / (Nu_b dT),
        delta_top = (T_c - T_cold) L / (Nu_t dT) (both L / (2 Nu) in a Boussinesq fluid)."""
        plates = self.case.plates
        delta_t, height = plates.t_hot - plates.t_cold, self.geometry.height
        values = series["centre_temperature"][window]
        centre = float(np.mean(values)) if values.size else float("nan")
        result = {"centre_temperature": centre, "plates_mean_temperature": 0.5 * (plates.t_hot + plates.t_cold),
                  "centre_shift_over_dT": (centre - 0.5 * (plates.t_hot + plates.t_cold)) / delta_t if delta_t > 0 else None}  # fmt: skip
        nu_b, nu_t = summary.get("nusselt_bottom_mean"), summary.get("nusselt_top_mean")
        if delta_t > 0 and nu_b and nu_t and nu_b > 0 and nu_t > 0:
            result["boundary_layer_bottom"] = (plates.t_hot - centre) * height / (nu_b * delta_t)
            result["boundary_layer_top"] = (centre - plates.t_cold) * height / (nu_t * delta_t)
        result["property_contrasts"] = self.fluid.property_contrasts  # rho, mu, lambda, c_p: hot vs cold
        return result

    # -- checkpoints ------------------------------------------------------------------------------------
    def save_checkpoint(self, path=None) -> Path:
        path = Path(path) if path is not None else self.output / CHECKPOINT
        s = self.solver
        metadata = {
            "time": s.time,
            "step": s.step_count,
            "dt": s.dt,
            "dt_constraint": s.dt_constraint,
            "outputs": getattr(self, "_outputs", 0),
            "wall_seconds": self.wall_seconds,
            "rbcsph_version": __version__,
        }
        save_checkpoint(path, s.particles.state(), metadata)
        return path

    def load_checkpoint(self, path=None) -> None:
        path = Path(path) if path is not None else self.output / CHECKPOINT
        arrays, metadata = load_checkpoint(path)
        s = self.solver
        s.particles.load_state(arrays)
        s.time, s.step_count = metadata["time"], metadata["step"]
        s.dt, s.dt_constraint = metadata["dt"], metadata["dt_constraint"]
        self._outputs = metadata["outputs"]
        self.wall_seconds = metadata["wall_seconds"]
        # The cell list must see the checkpoint's order; the rates came with it,
        # the predictions are rebuilt by the next kick.
        s.integrator.synchronise_predictions()
        s.cells._bin(s.particles.position)

    @classmethod
    def resume(cls, directory, overrides=()):
        """Continue the run in ``directory`` from its checkpoint."""
        from rbcsph.config.case import load_case

        directory = Path(directory)
        case = load_case(directory / "case.resolved.toml", overrides)
        simulation = cls(case, output=directory, initialise=False)
        simulation.load_checkpoint()
        return simulation
