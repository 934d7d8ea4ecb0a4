"""What a run does besides stepping, and when: callbacks with a schedule.

A :class:`Scheduled` pairs an action ``action(simulation)`` with a schedule:
:class:`EverySteps` (every n steps) or :class:`EveryTime` (every n-th multiple of
an output interval of simulated time). The builder installs them from the
case's ``[output]`` and ``[render]`` tables (:func:`rbcsph.build.outputs.schedules`);
:class:`Schedules` runs them in their order after every step, and all at the
start of a fresh run. A resumed run takes its phase from the solver's step and
time, so frames, renders and checkpoints continue their series.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

#: Relative tolerance of "simulated time reached an output time" (round-off of summed steps).
TIME_TOLERANCE = 1e-12


@dataclass
class EverySteps:
    """Due at every step that is a multiple of ``steps``."""

    steps: int

    def start(self, step: int, time: float) -> None:
        pass

    def due(self, step: int, time: float) -> bool:
        return step % self.steps == 0

    def next_due(self, step: int, time: float) -> tuple[float, float]:
        """(steps from ``step`` to the next step that is due, inf): the solver may run that many
        steps before :meth:`due` is asked again."""
        return self.steps - step % self.steps, math.inf


@dataclass
class EveryTime:
    """Due at the output times k * ``interval`` [s] with k a multiple of ``every``.

    ``index`` is the number k of the last output time passed; :meth:`start` sets it
    from the current time, so that a resumed run keeps the series' phase.
    """

    interval: float
    every: int = 1
    index: int = field(default=0, init=False)

    def start(self, step: int, time: float) -> None:
        self.index = math.floor(time / self.interval + 1e-9)

    def due(self, step: int, time: float) -> bool:
        if time < self._next_time():
            return False
        self.index += 1
        return self.index % self.every == 0

    def next_due(self, step: int, time: float) -> tuple[float, float]:
        """(inf, the time from which :meth:`due` counts the next output time): the solver may
        run until the first step that reaches it."""
        return math.inf, self._next_time()

    def _next_time(self) -> float:
        return (self.index + 1) * self.interval * (1 - TIME_TOLERANCE)


@dataclass
class Scheduled:
    """``action(simulation)`` on ``schedule``; ``name`` for reports."""

    name: str
    schedule: EverySteps | EveryTime
    action: object

    def __repr__(self):
        return f"Scheduled({self.name!r}, {self.schedule})"


class Schedules:
    """The run's scheduled actions, in the order they run at a step where several are due.

    ``seconds`` sums the wall time of each action's calls by its name (where a run's time
    goes besides stepping: the summary's ``wall_seconds_split``); ``last_step`` is the step
    at which each action last ran."""

    def __init__(self, entries=()):
        self.entries = list(entries)
        self.seconds: dict[str, float] = {}
        self.last_step: dict[str, int] = {}

    def __iter__(self):
        return iter(self.entries)

    def __repr__(self):
        return f"Schedules({[e.name for e in self.entries]})"

    def add(self, entry: Scheduled) -> None:
        self.entries.append(entry)

    def start(self, step: int, time: float) -> None:
        for entry in self.entries:
            entry.schedule.start(step, time)

    def run_all(self, simulation) -> None:
        """Every action, whatever its schedule (the initial state of a fresh run)."""
        for entry in self.entries:
            self._call(entry, simulation)

    def run_named(self, names, simulation) -> None:
        """The actions called ``names``, now, in the schedules' order (their schedules untouched)."""
        for entry in self.entries:
            if entry.name in names:
                self._call(entry, simulation)

    def _call(self, entry: Scheduled, simulation) -> None:
        self.last_step[entry.name] = simulation.solver.step_count
        started = time.perf_counter()
        try:
            entry.action(simulation)
        finally:
            self.seconds[entry.name] = self.seconds.get(entry.name, 0.0) + time.perf_counter() - started

    def next_due(self, step: int, time: float) -> tuple[float, float]:
        """How far the solver may run before a schedule must be asked again: (steps, the
        time whose first step reaches it); inf where nothing limits it."""
        steps, stop = math.inf, math.inf
        for entry in self.entries:
            entry_steps, entry_stop = entry.schedule.next_due(step, time)
            steps, stop = min(steps, entry_steps), min(stop, entry_stop)
        return steps, stop

    def after_step(self, simulation) -> None:
        s = simulation.solver
        for entry in self.entries:
            if entry.schedule.due(s.step_count, s.time):
                self._call(entry, simulation)
