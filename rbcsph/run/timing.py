"""A run's wall time, predicted from a short measurement of its own steps and outputs.

The cost of a step depends on the machine, the load on it, the thread count, the
particle count and the physics switched on, so no constant predicts it (a small run
is mostly fixed cost per step, a large one per particle; docs/performance.md). Before
a run starts, :func:`measure_run_cost` times the run's own solver for a fraction of a
second from a copy of its state, then puts the state back: the run then continues
bitwise as if nothing had happened (the same restore as a resume from a checkpoint).
Each scheduled action (diagnostics row, health check, particle frame, rendered frame,
checkpoint) is timed once on the same state, writing into a temporary folder.
"""

from __future__ import annotations

import logging
import math
import tempfile
import time
import types
from dataclasses import dataclass, field
from pathlib import Path

log = logging.getLogger(__name__)

#: Wall time [s] and steps at most spent measuring the steps (after one that compiles).
MEASURE_SECONDS = 0.5
MEASURE_MAX_STEPS = 400


@dataclass(frozen=True)
class RunCost:
    """Measured seconds per step and per call of each scheduled action (by its name)."""

    seconds_per_step: float
    steps_measured: int
    seconds_per_action: dict = field(default_factory=dict)

    def run_seconds(self, sim, steps: int) -> float:
        """Predicted seconds of the ``steps`` steps still to run and of the actions due on the
        way (the plots at the end not counted)."""
        total = steps * self.seconds_per_step
        for entry in sim.schedules:
            total += due_count(entry.schedule, sim, steps) * self.seconds_per_action.get(entry.name, 0.0)
        return total


def steps_to_run(sim) -> int:
    """Steps still to run: to t_end, or to run.max_steps where that comes first (a resumed run
    counts from its checkpoint)."""
    control = sim.control
    steps = math.ceil(max(control.t_end - sim.solver.time, 0.0) / sim.solver.dt)
    if control.max_steps is not None:
        steps = min(steps, control.max_steps - sim.solver.step_count)
    return max(steps, 0)


def due_count(schedule, sim, steps: int) -> float:
    """How often ``schedule`` falls due in the next ``steps`` steps, up to t_end."""
    interval = getattr(schedule, "interval", None)
    if interval is None:  # EverySteps
        return steps / schedule.steps
    end = sim.control.t_end
    if sim.control.max_steps is not None and sim.solver.dt > 0:  # a step budget may end the run first
        end = min(end, sim.solver.time + steps * sim.solver.dt)
    return max(math.floor(end / interval + 1e-9) - math.floor(sim.solver.time / interval + 1e-9), 0) / schedule.every


def measure_run_cost(sim, seconds: float = MEASURE_SECONDS, max_steps: int = MEASURE_MAX_STEPS) -> RunCost:
    """Time ``sim``'s steps and scheduled actions on a copy of its state, then restore the state.
    A short run measures no more steps than it has, and no action that it will not call."""
    s = sim.solver
    left = steps_to_run(sim)
    max_steps = min(max_steps, max(left, 1))
    saved = s.particles.state(), s.time, s.step_count, s.dt, s.dt_constraint
    try:
        s.advance(1)  # compiles the step on first use: not part of the cost
        steps, started = 0, time.perf_counter()
        while steps < max_steps and time.perf_counter() - started < seconds:
            steps += s.advance(min(20, max_steps - steps))
        per_step = (time.perf_counter() - started) / max(steps, 1)
        with tempfile.TemporaryDirectory(prefix="rbcsph-timing-") as folder:
            actions = {entry.name: action_seconds(sim, entry, Path(folder)) for entry in sim.schedules
                       if due_count(entry.schedule, sim, left) > 0}  # fmt: skip
    finally:
        state, s.time, s.step_count, s.dt, s.dt_constraint = saved
        s.particles.load_state(state)
        s.integrator.synchronise_predictions()
        s.cells.rebin(s.particles)
    return RunCost(per_step, steps, actions)


def action_seconds(sim, entry, folder: Path) -> float:
    """Seconds of one call of a scheduled action, run so that it writes only into ``folder``
    (the second call: the first may import or compile); 0 if it cannot run here."""
    from rbcsph.output.vtu import ParticleWriter

    call = {"diagnostics": sim.record, "checkpoint": lambda: sim.save_checkpoint(folder / "checkpoint.npz"),
            "frames": lambda: ParticleWriter(folder / "frames_timing", entry.action.write_walls)(sim)}.get(entry.name)
    repeat = 1
    try:
        if entry.name == "render":  # draws the newest frame of the folder, one field timed
            ParticleWriter(folder, False)(sim)
            shim = types.SimpleNamespace(output=folder, description=sim.description, fluid=sim.fluid)
            renderer = type(entry.action)(entry.action.fields[:1], entry.action.size)
            call, repeat = (lambda: renderer(shim)), len(entry.action.fields)
        elif call is None:  # the health check: reads the state, writes nothing
            call = lambda: entry.action(sim)  # noqa: E731
        call()
        started = time.perf_counter()
        call()
        return (time.perf_counter() - started) * repeat
    except Exception as error:  # noqa: BLE001 - a measurement never stops a run
        log.debug("could not time %s: %s", entry.name, error)
        return 0.0
