"""Refusal before a hopeless run: the checks a case passes before anything is allocated.

Each refusal is a UserError (one line, exit 2) naming the case keys that cause it:
derived fluid numbers that are not finite or not positive, a flow faster than the
sound speed allows, a compression that the hydrostatic set-up cannot hold, a
perturbation that leaves the equation of state's range, a memory estimate above
what the machine has, or a step count that no run finishes (docs/robustness.md).
"""

from __future__ import annotations

import math
import os
from contextlib import contextmanager
from dataclasses import dataclass

from rbcsph.errors import UserError
from rbcsph.fluids.model import FluidError
from rbcsph.run.health import MACH_LIMIT

#: Measured resident memory per particle [bytes] of a built solver (quick start at 64 and
#: 160 particles per height in 2-D, the cube at 12 and 24 in 3-D; docs/robustness.md),
#: rounded up, and the fixed cost of the runtime and its compiled kernels.
BYTES_PER_PARTICLE = {2: 600, 3: 3000}
FIXED_BYTES = 256 << 20
#: More steps than this is no run that finishes (a few hundred days at 1e4 particles).
MAX_STEPS = 10**9
#: Largest hydrostatic compression g L / c^2 the set-up holds (the profile stops contracting).
MAX_COMPRESSION = 0.5

#: The case keys behind each derived number, for the messages.
KEYS = {
    "density": "fluid.density, fluid.pressure, plates.*",
    "viscosity": "fluid.rayleigh, fluid.prandtl, fluid.viscosity, cell.height",
    "conductivity": "fluid.rayleigh, fluid.prandtl, fluid.conductivity, fluid.heat_capacity, cell.height",
    "heat_capacity_p": "fluid.heat_capacity",
    "expansion": "fluid.expansion",
    "sound_speed": "numerics.sound_speed, numerics.sound_speed_factor",
    "free_fall_velocity": "fluid.expansion, fluid.gravity, cell.height, plates.*",
}


@contextmanager
def numbers_of(case, eos_range: bool = False):
    """Arithmetic that overflows (or, with ``eos_range``, leaves the equation of state's range)
    while the case's numbers are turned into a cell: a UserError, not a traceback."""
    kinds = (OverflowError, ZeroDivisionError, FloatingPointError) + ((ValueError,) if eos_range else ())
    try:
        yield
    except FluidError:
        raise
    except kinds as error:
        raise UserError(f"{case.name}: its numbers do not make a cell that can be set up ({type(error).__name__}: "
                        f"{error}): check cell.height, {KEYS['density']}, fluid.heat_capacity, "
                        f"fluid.expansion, {KEYS['sound_speed']}") from None  # fmt: skip


@dataclass(frozen=True)
class Limits:
    """What the checks allow: ``max_memory`` [bytes] (None: the machine's available memory)
    and ``force`` (run even with an absurd step count)."""

    max_memory: float | None = None
    force: bool = False


def check_fluid(case, fluid) -> None:
    """The fluid's derived numbers are finite and positive, and the flow fits the sound speed."""
    for name, keys in KEYS.items():
        value = getattr(fluid, name)
        if not (math.isfinite(value) and (value > 0 or name == "free_fall_velocity" and value == 0)):
            raise UserError(f"{case.name}: the {name.replace('_', ' ')} comes out as {value:.4g}: check {keys}")
    for name, positive in (("rayleigh", False), ("prandtl", True), ("diffusivity", True), ("kinematic_viscosity", True)):
        value = getattr(fluid, name)  # Ra = 0 (no buoyancy) is a case of its own; the others need > 0
        if not (math.isfinite(value) and (value > 0 if positive else value >= 0)):
            raise UserError(f"{case.name}: {name.replace('_', ' ')} = {value:.4g}: check {KEYS['viscosity']}")
    mach = 0.3 * fluid.free_fall_velocity / fluid.sound_speed  # |v|max ~ 0.3 U_ff (docs/physics.md §4.4)
    if not mach <= MACH_LIMIT:
        raise UserError(f"{case.name}: the expected Mach number {mach:.3g} exceeds {MACH_LIMIT}: raise "
                        f"{KEYS['sound_speed']}")  # fmt: skip
    compression = fluid.gravity * case.cell.height / fluid.sound_speed**2
    if not compression <= MAX_COMPRESSION:
        raise UserError(f"{case.name}: the hydrostatic compression g L / c^2 = {compression:.3g} exceeds "
                        f"{MAX_COMPRESSION}: raise {KEYS['sound_speed']} or lower cell.height, fluid.gravity")  # fmt: skip
    if not 1.0 / fluid.sound_speed > 0:  # c so large that dt = C h / c underflows
        raise UserError(f"{case.name}: sound speed {fluid.sound_speed:.4g} m/s: lower {KEYS['sound_speed']}")
    check_perturbation(case, fluid)


def check_time_step(case, fluid, limits: Limits) -> None:
    """The run's time step from the case alone (acoustic, viscous and conduction limits at
    the nominal h, docs/physics.md §6): an underflow, or more than MAX_STEPS steps to
    run.t_end (unless forced), is refused naming what sets it."""
    n = case.numerics
    h = case.resolution.smoothing_ratio * case.cell.height / case.resolution.particles_per_height
    limits_by = {
        "the acoustic limit (numerics.sound_speed, numerics.sound_speed_factor)": n.cfl * h / fluid.sound_speed,
        "the viscous limit (fluid.rayleigh, fluid.prandtl, fluid.viscosity)": n.viscous_number * h * h
        / fluid.kinematic_viscosity,
        "the conduction limit (fluid.rayleigh, fluid.prandtl, fluid.conductivity)": n.heat_number * h * h
        / fluid.diffusivity,
    }  # fmt: skip
    if n.dt is not None:
        limits_by = {"numerics.dt": n.dt}
    which = min(limits_by, key=limits_by.get)
    check_steps(case, limits_by[which], which, limits)


def check_perturbation(case, fluid) -> None:
    """The perturbed initial temperatures lie inside the equation of state's range."""
    low, high = fluid.eos.temperature_range
    swing = case.initial.amplitude * fluid.temperature_difference
    if not (case.plates.t_cold - swing > low and case.plates.t_hot + swing < high):
        raise UserError(f"{case.name}: initial.amplitude = {case.initial.amplitude:g} (x dT = {swing:.4g} K) takes "
                        f"temperatures outside the EOS range ({low:.6g}, {high:.6g}) K")  # fmt: skip


def particle_estimate(geometry) -> int:
    """Fluid and wall particles of the cell: lattice planes plus wall layers on every wall."""
    count = 1
    for d, layers in enumerate(geometry.layers):
        walls = 0 if (geometry.periodic and d < geometry.dim - 1) else 2 * geometry.wall_layers[d]
        count *= layers + walls
    return count


def available_memory() -> float:
    """The memory a new run can have [bytes]: MemAvailable of /proc/meminfo, else all of it."""
    try:
        with open("/proc/meminfo") as stream:
            for line in stream:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


def check_memory(case, geometry, limits: Limits) -> None:
    count = particle_estimate(geometry)
    need = FIXED_BYTES + count * BYTES_PER_PARTICLE[geometry.dim]
    have, source = ((limits.max_memory, "--max-memory") if limits.max_memory is not None
                    else (available_memory(), "available on this machine"))  # fmt: skip
    if need > have:
        raise UserError(f"{case.name}: about {count:.3g} particles need ~{need / 2**30:.3g} GiB, more than the "
                        f"{have / 2**30:.3g} GiB {source}: lower resolution.particles_per_height or "
                        f"cell.aspect_ratio")  # fmt: skip


def check_steps(case, dt: float, which: str, limits: Limits) -> None:
    """A time step ``dt`` [s] (set by ``which``) that underflows, or more than MAX_STEPS
    steps to run.t_end (or run.max_steps) unless forced: both refused naming what sets it.
    Checked on the estimate of check_time_step, and again on the built solver's dt (the
    force limit, which no estimate has, may be the smaller)."""
    steps = case.run.t_end / dt if dt > 0 else math.inf
    if not (dt > 0 and math.isfinite(steps)):
        raise UserError(f"{case.name}: the time step underflows ({dt:.3g} s, set by {which})")
    if min(steps, case.run.max_steps or math.inf) > MAX_STEPS and not limits.force:
        raise UserError(f"{case.name}: {steps:.3g} steps of {dt:.3g} s (set by {which}) to run.t_end = "
                        f"{case.run.t_end:g} s, more than {MAX_STEPS:.0e}: shorten run.t_end or change those keys "
                        f"(--force runs it anyway)")  # fmt: skip
