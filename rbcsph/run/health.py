"""Blow-up detection: is the state still physical? (checked every output interval;
escapes also at every diagnostics row)

A failed check raises :class:`RunFailure`, whose message says what went wrong,
where (particle, position, step, time) and the likely cause, so that the user
can change the time step, the sound speed or the wall model instead of reading
a traceback.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rbcsph.sph.particles import FLUID

#: Mach number above which the weakly compressible model is no longer trusted.
MACH_LIMIT = 0.3


@dataclass(frozen=True)
class HealthSettings:
    """What the checks need to know of the numerics: a fixed time step [s] (or None) and the
    CFL number (for the hint), whether the wall surface barrier is on, and what an
    escaped particle does ("fail" or "warn")."""

    fixed_dt: float | None
    cfl: float
    surface_barrier: bool
    on_escape: str


class RunFailure(RuntimeError):
    """The state became unphysical; ``reason`` is a short tag for summaries."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


def _where(solver, index: int) -> str:
    p = solver.particles
    position = p.get("position")[index]
    identity = int(p.get("identity")[index])
    coordinates = ", ".join(f"{value:.6g}" for value in position)
    return f"particle {identity} at ({coordinates}) m, step {solver.step_count}, t = {solver.time:.6g} s"


def _time_step_hint(simulation) -> str:
    """A fixed dt above the adaptive limit is the first suspect."""
    fixed = simulation.health.fixed_dt
    if fixed is None:
        return ""
    e = simulation.solver.integrator.extrema()
    acoustic = simulation.health.cfl * simulation.solver.settings.smoothing_length / max(
        e["max_sound_speed"] + e["max_speed"], 1e-300
    )
    if fixed > acoustic:
        return f" The fixed time step numerics.dt = {fixed:.3g} s exceeds the acoustic limit {acoustic:.3g} s."
    return ""


def check_state(simulation) -> None:
    """Raise :class:`RunFailure` for NaN/Inf, collapsed density, temperatures
    outside the EOS range, escaped particles or a Mach number above the limit."""
    try:
        _check(simulation)
    except RunFailure as failure:
        hint = _time_step_hint(simulation)
        if hint:
            raise RunFailure(failure.reason, f"{failure}{hint}") from None
        raise


def escape_message(simulation) -> str | None:
    """What to say about the fluid particles beyond a wall surface, or None if there are none."""
    s = simulation.solver
    p = s.particles
    escaped = simulation.diagnostics.escaped(p.get("position"), p.get("kind"))
    if not escaped.any():
        return None
    index = int(np.flatnonzero(escaped)[0])
    barrier = ("raise numerics.surface_barrier_range or numerics.lennard_jones_strength" if simulation.health.surface_barrier
               else "switch on numerics.lennard_jones (the wall surface barrier)")  # fmt: skip
    return (f"{np.count_nonzero(escaped)} fluid particles left the cell ({_where(s, index)}). "
            f"Likely cause: the walls are too weak for the flow: raise the sound speed or {barrier}.")


def check_escapes(simulation) -> None:
    """Raise :class:`RunFailure` if a fluid particle is beyond a wall surface."""
    message = escape_message(simulation)
    if message is not None:
        raise RunFailure("escaped", message)


def _check(simulation) -> None:
    s = simulation.solver
    p = s.particles
    fluid = p.get("kind") == FLUID
    for name in ("position", "velocity", "entropy", "density", "temperature"):
        values = p.get(name)
        bad = ~np.isfinite(values if values.ndim == 1 else values.sum(axis=1)) & fluid
        if bad.any():
            index = int(np.flatnonzero(bad)[0])
            raise RunFailure("not_finite", f"{name} is NaN or Inf ({np.count_nonzero(bad)} particles; first: "
                             f"{_where(s, index)}). Likely cause: the time step is too large for the forces "
                             f"(numerics.dt, numerics.cfl) or the sound speed too low.")  # fmt: skip
    density = p.get("density")
    reference = simulation.fluid.density
    collapsed = fluid & ((density <= 0.0) | (density < 0.5 * reference) | (density > 2.0 * reference))
    if collapsed.any():
        index = int(np.flatnonzero(collapsed)[0])
        raise RunFailure("density", f"density {density[index]:.4g} kg/m^3 is outside [0.5, 2] x {reference:.4g} "
                         f"({_where(s, index)}). Likely cause: particles clumping or tearing apart (tensile "
                         f"instability: check numerics.artificial_pressure and numerics.lennard_jones) or a "
                         f"too-low sound speed.")  # fmt: skip
    low, high = simulation.fluid.eos.temperature_range
    temperature = p.get("temperature")
    outside = fluid & ((temperature <= max(low, 0.0)) | (temperature >= high))
    if outside.any():
        index = int(np.flatnonzero(outside)[0])
        raise RunFailure("temperature", f"temperature {temperature[index]:.6g} K is outside the EOS range "
                         f"({low:.6g}, {high:.6g}) K ({_where(s, index)}). Likely cause: the time step is too "
                         f"large for conduction (numerics.heat_number) or a plate temperature outside the model.")  # fmt: skip
    if simulation.health.on_escape == "fail":
        check_escapes(simulation)
    speed = np.linalg.norm(p.get("velocity")[fluid], axis=1)
    mach = speed / np.maximum(p.get("sound_speed")[fluid], 1e-300)
    if mach.max() > MACH_LIMIT:
        index = int(np.flatnonzero(fluid)[np.argmax(mach)])
        raise RunFailure("mach", f"Mach number {mach.max():.3g} exceeds {MACH_LIMIT} ({_where(s, index)}). "
                         f"Likely cause: the sound speed is too low for this flow "
                         f"(raise numerics.sound_speed_factor).")  # fmt: skip
