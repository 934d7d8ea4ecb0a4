"""What a run reports: ``info`` before it starts, ``summary.json`` at its end, and the warnings of both."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np

from rbcsph import __version__
from rbcsph.fluids.model import HYDROSTATIC_COMPRESSION_LIMIT
from rbcsph.output.files import DIAGNOSTICS, read_diagnostics
from rbcsph.run.steady import halves_changes
from rbcsph.run.timing import steps_to_run
from rbcsph.sph.particles import FLUID

#: Smallest pair distance over dr below which a run is reported as clumped: two
#: particles that close have lost the kernel's repulsion (W'(0) = 0) and may stick.
CLUMPING_LIMIT = 0.1


def git_commit() -> str | None:
    """The commit of the rbcsph checkout, if it is one (for tracing results)."""
    try:
        done = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                              text=True, timeout=10, check=False)  # fmt: skip
        return done.stdout.strip() or None if done.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def clumping_warning(closest: float | None) -> str | None:
    """The summary's warning when the smallest pair distance (over dr) fell below CLUMPING_LIMIT."""
    if closest is None or not closest < CLUMPING_LIMIT:
        return None
    return (f"particles clumped: the smallest pair distance reached {closest:.2g} dr (< {CLUMPING_LIMIT} dr; "
            f"tensile instability where the pressure is negative): check numerics.artificial_pressure and "
            f"numerics.lennard_jones (the repulsive core), or raise the resolution")  # fmt: skip


def run_info(sim, cost=None) -> dict:
    """Particle counts, dimensionless numbers, time scales, dt and, with ``cost`` (a
    :class:`rbcsph.run.timing.RunCost`), the predicted wall time."""
    kind = sim.solver.particles.get("kind")
    fluid, d, control = sim.fluid, sim.description, sim.control
    dt, constraint = sim.solver.dt, sim.solver.dt_constraint
    steps = steps_to_run(sim)
    n = int(kind.size)
    speed_estimate = 0.3 * fluid.free_fall_velocity  # |v|max ~ 0.3 U_ff (docs/physics.md §4.4)
    info = {
        "case": d.case_name,
        "dim": d.dim,
        "periodic": d.periodic,
        "particles": n,
        "fluid_particles": int(np.sum(kind == FLUID)),
        "wall_particles": int(np.sum(kind != FLUID)),
        "aspect_ratio": d.aspect_ratio,
        "spacing": d.spacing,
        "smoothing_length": sim.smoothing_length,
        **fluid.summary(),
        "expected_mach": speed_estimate / fluid.sound_speed,
        "compression": fluid.gravity * d.height / fluid.sound_speed**2,
        "dt": dt,
        "dt_constraint": constraint,
        "steps": steps,
        "t_end": control.t_end,
        "steady_window": control.steady_window,  # set: the run may end steady before t_end
    }
    if cost is not None:
        info["measured_seconds_per_step"] = cost.seconds_per_step
        info["predicted_wall_seconds"] = cost.run_seconds(sim, steps)
        info["measured_seconds_per_action"] = dict(cost.seconds_per_action)
    info["warnings"] = warnings(info, d.height, d.spacing)
    return info


def warnings(info: dict, height: float, spacing: float) -> list[str]:
    """Legal but physically poor choices (docs/physics.md §4.4)."""
    found = []
    if info["expected_mach"] > 0.1:
        found.append(f"expected Mach {info['expected_mach']:.3f} > 0.1: raise numerics.sound_speed_factor")
    # at the default factor the compression is the limit itself, up to round-off
    if info["compression"] > HYDROSTATIC_COMPRESSION_LIMIT * (1.0 + 1e-9):
        found.append(f"hydrostatic compression g L / c^2 = {info['compression']:.3f} > "
                     f"{HYDROSTATIC_COMPRESSION_LIMIT}: raise the sound speed")  # fmt: skip
    if info["dt_constraint"] not in ("acoustic", "fixed"):
        found.append(f"dt = {info['dt']:.3g} s is set by the {info['dt_constraint']} limit, not the acoustic one: "
                     f"diffusion, not sound, sets the cost of this run")  # fmt: skip
    rayleigh = info["rayleigh"]
    if rayleigh > 0 and math.isfinite(rayleigh):
        boundary_layer = 0.5 * height / max(1.0, 0.14 * rayleigh ** (2 / 7))  # L / (2 Nu)
        across = boundary_layer / spacing
        if across < 4:
            found.append(f"only {across:.1f} particles across the thermal boundary layer (< 4): raise resolution")
    return found


def run_summary(sim) -> dict:
    """``summary.json``: status, numbers, means over the averaging window, warnings."""
    import taichi as ti

    from rbcsph.config.runtime import current_settings

    d, control, info = sim.description, sim.control, sim.fluid.summary()
    n = sim.solver.particles.count
    steps = sim._steps_this_run if sim._steps_this_run is not None else sim.solver.step_count
    summary = {
        "status": sim.status,
        "ended_by": sim.ended_by if sim.status == "completed" else None,
        "case": d.case_name,
        "rayleigh": info["rayleigh"],
        "prandtl": info["prandtl"],
        "property_contrasts": info["property_contrasts"],  # rho, mu, lambda, c_p: hot vs cold plate
        "aspect_ratio": d.aspect_ratio,
        "dim": d.dim,
        "particles": n,
        "fluid_particles": sim.solver.fluid_count,
        "steps": sim.solver.step_count,
        "time": sim.solver.time,
        "t_end": control.t_end,
        "wall_seconds": sim.wall_seconds,
        "wall_seconds_split": wall_seconds_split(sim),
        "particle_steps_per_second": n * steps / sim._run_seconds if sim._run_seconds > 0 else None,
        "rbcsph_version": __version__,
        "taichi_version": ".".join(str(v) for v in ti.__version__),
    }
    settings = current_settings()
    if settings is not None:
        summary.update(arch=settings.arch, precision=settings.precision, threads=settings.threads)
    path = sim.output / DIAGNOSTICS
    if sim.write and path.exists():
        summary.update(_series_statistics(sim, read_diagnostics(path)))
    summary["warnings"] = sim.info()["warnings"] + _run_warnings(sim, summary)
    summary["git_commit"] = git_commit()
    summary["case_resolved"] = d.case_resolved
    return summary


def wall_seconds_split(sim) -> dict:
    """Where the time loop's ``wall_seconds`` went: each scheduled action's calls by name
    (diagnostics rows, health checks, frames, renders, checkpoints), the rest ``steps``."""
    actions = {name: seconds for name, seconds in sorted(sim.action_seconds.items())}
    return {"steps": max(sim.wall_seconds - sum(actions.values()), 0.0), **actions}


def _series_statistics(sim, series: dict) -> dict:
    """Means over the averaging window and the extremes of the diagnostics series."""
    if not series:
        return {}
    control, watch = sim.control, sim.steady
    start = control.t_end * (1.0 - control.average_window)
    if watch is not None and watch.steady is not None:  # the window that was found steady
        start = watch.window_start
    window = series["time"] >= start
    # the halves' test of rbcsph.run.steady over the averaging window, whatever ended the run
    found = {"average_window_start": start,
             "average_window_halves_changes": halves_changes(series["time"], series, start, sim.solver.time)}
    if watch is not None:
        found["steady"] = {"window_seconds": watch.window, "tolerance": watch.tolerance,
                           "reached": watch.steady is not None}
    for name in ("nusselt_bottom", "nusselt_top", "nusselt_volume", "reynolds"):
        values = series[name][window]
        found[f"{name}_mean"] = float(np.mean(values)) if values.size else None
    found["non_boussinesq"] = non_boussinesq(sim, series["centre_temperature"][window], found)
    found["escaped_max"] = int(np.max(series["escaped"]))
    found["min_pair_distance_over_dr"] = float(np.min(series["min_pair_distance"]))
    found["mach_max"] = float(np.max(series["mach_max"]))
    return found


def _run_warnings(sim, summary: dict) -> list[str]:
    found = []
    if summary.get("escaped_max"):
        first = sim.first_escape or {}
        found.append(f"fluid particles left the cell: up to {summary['escaped_max']} at once"
                     + (f", first at step {first['step']} (t = {first['time']:.6g} s)" if first else "")
                     + " (run.on_escape = 'warn')")  # fmt: skip
    steady = summary.get("steady")
    if steady and not steady["reached"] and summary.get("ended_by") == "t_end":
        changes = summary.get("average_window_halves_changes") or {}
        worst = max((abs(c) for c in changes.values()), default=float("nan"))
        found.append(f"not steady by t_end: the halves of the last {steady['window_seconds']:.4g} s never agreed "
                     f"within {steady['tolerance']:.3g} (the averaging window's differ by up to {worst:.3g}); "
                     f"raise run.t_end or look at the series")  # fmt: skip
    clumped = clumping_warning(summary.get("min_pair_distance_over_dr"))
    if clumped:
        found.append(clumped)
    return found


def non_boussinesq(sim, centre_temperatures: np.ndarray, means: dict) -> dict:
    """Centre temperature against the plates' mean and the thermal boundary
    layers from the slope at the plates: delta_bottom = (T_hot - T_c) L / (Nu_b dT),
    delta_top = (T_c - T_cold) L / (Nu_t dT) (both L / (2 Nu) in a Boussinesq fluid)."""
    d = sim.description
    delta_t, mean_plates = d.t_hot - d.t_cold, 0.5 * (d.t_hot + d.t_cold)
    centre = float(np.mean(centre_temperatures)) if centre_temperatures.size else float("nan")
    result = {"centre_temperature": centre, "plates_mean_temperature": mean_plates,
              "centre_shift_over_dT": (centre - mean_plates) / delta_t if delta_t > 0 else None}  # fmt: skip
    nu_b, nu_t = means.get("nusselt_bottom_mean"), means.get("nusselt_top_mean")
    if delta_t > 0 and nu_b and nu_t and nu_b > 0 and nu_t > 0:
        result["boundary_layer_bottom"] = (d.t_hot - centre) * d.height / (nu_b * delta_t)
        result["boundary_layer_top"] = (centre - d.t_cold) * d.height / (nu_t * delta_t)
    result["property_contrasts"] = sim.fluid.property_contrasts  # rho, mu, lambda, c_p: hot vs cold
    return result
