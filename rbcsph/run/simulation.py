"""A convection run: the time loop, its scheduled outputs, checkpoints and the failure record.

    sim = build_simulation(load_case("cases/quickstart.toml"), output="runs/quick")
    summary = sim.run()

:func:`rbcsph.build.build_simulation` assembles a :class:`Simulation` from a case;
the loop advances the solver to ``t_end`` (or ``max_steps``) and runs the
scheduled actions (:mod:`rbcsph.run.schedules`) after each step. A resumed run
continues bitwise like an uninterrupted one.
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
from pathlib import Path

from rbcsph import __version__
from rbcsph.errors import DamagedFile
from rbcsph.output.files import CHECKPOINT, DIAGNOSTICS, SUMMARY, DiagnosticsLog, load_checkpoint, save_checkpoint
from rbcsph.output.files import write_json
from rbcsph.run.diagnostics import COLUMNS
from rbcsph.run.health import RunFailure, check_escapes, escape_message
from rbcsph.run.schedules import Schedules
from rbcsph.run.steady import SteadyWatch

log = logging.getLogger(__name__)

RESOLVED_CASE = "case.resolved.toml"


def physics_hash(physics: dict) -> str:
    """SHA-256 of the physics keys (sorted JSON): the identity of an experiment."""
    return hashlib.sha256(json.dumps(physics, sort_keys=True).encode()).hexdigest()


class Simulation:
    """One convection run, as :func:`rbcsph.build.build_simulation` assembles it.

    Attributes
    ----------
    solver : rbcsph.sph.solver.Solver
    fluid : rbcsph.fluids.model.FluidModel
    geometry : rbcsph.setup.convection_cell.CellGeometry
    plate : (N,) int array, -1 bottom plate, +1 top, 0 elsewhere (creation order)
    diagnostics : rbcsph.run.diagnostics.CellDiagnostics
    description : rbcsph.run.description.RunDescription
    control : rbcsph.run.description.RunControl
    health : rbcsph.run.health.HealthSettings
    schedules : rbcsph.run.schedules.Schedules
        What runs after a step (diagnostics rows, health checks, frames, renders,
        checkpoints); :meth:`run` runs them all at the start of a fresh run.
    steady : rbcsph.run.steady.SteadyWatch or None
        With ``control.steady_window``: ends the run at the first steady diagnostics row.
    at_end : list of callable
        ``action(simulation)`` once a run has completed (the plots).
    output : Path
    write : bool
        Write run files (diagnostics, checkpoints, summary, the resolved case).
    """

    def __init__(self, solver, fluid, geometry, plate, diagnostics, description, control, health, output,
                 write: bool = True, resolved_case: str = ""):
        self.solver, self.fluid, self.geometry, self.plate = solver, fluid, geometry, plate
        self.diagnostics, self.description, self.control, self.health = diagnostics, description, control, health
        self.output = Path(output)
        self.write = write
        self.resolved_case = resolved_case
        self.schedules = Schedules()
        self.at_end = []
        self.wall_seconds = 0.0
        self.action_seconds: dict[str, float] = {}  # of wall_seconds, spent in each scheduled action
        self.status = "created"
        self.first_escape = None  # the first diagnostics row that counted an escape (on_escape "warn")
        self.progress = None  # progress(row) at every diagnostics row, during run()
        self.log = None  # the DiagnosticsLog of the current run()
        self.steady = None  # the SteadyWatch of the current run(), if the case asks for one
        self._run_seconds, self._steps_this_run = 0.0, None

    def __repr__(self):
        return f"Simulation({self.description.case_name!r}, {self.solver!r})"

    @property
    def smoothing_length(self) -> float:
        return self.solver.settings.smoothing_length

    # -- the loop ----------------------------------------------------------------------------
    def run(self, progress=None, stop=None) -> dict:
        """Advance to ``t_end`` (or ``max_steps``, or the first steady row), running the scheduled actions.

        ``progress(row)`` is called at each diagnostics row; ``stop()`` returning True
        ends the run after the current step (interruptions).
        """
        if self.write:
            from rbcsph.run.directory import RunLock

            with RunLock(self.output):  # a run directory belongs to one run (the CLI holds it already)
                return self._run(progress, stop)
        return self._run(progress, stop)

    def _run(self, progress, stop) -> dict:
        s, fresh = self.solver, self.solver.step_count == 0
        self._open(fresh)
        self.progress, self.status = progress, "running"
        started, steps_at_start = time.perf_counter(), s.step_count
        interrupted = False
        try:
            if fresh:
                self.schedules.run_all(self)  # the initial state: row, check, frame, checkpoint
            while self._continues():
                self.advance_to_next_action()
                if stop is not None and stop():
                    interrupted = True
                    break
            if self.ended_by == "steady":
                self._final_frame()  # checked like any frame: a bad state fails the run here too
        except Exception as error:
            self._fail(error, started, steps_at_start)
            raise
        self.status = "interrupted" if interrupted else "completed"
        self._close(started, steps_at_start)
        if self.write:
            self.save_checkpoint()
        summary = self.summary()
        if self.write:
            write_json(self.output / SUMMARY, summary)
        if self.status == "completed":
            for action in self.at_end:
                action(self)
        return summary

    def advance_to_next_action(self) -> None:
        """The steps up to the next one after which a scheduled action is due (or the end),
        without Python in between where the solver fuses steps (rbcsph.sph.fused_steps);
        then the actions that are due."""
        s, c = self.solver, self.control
        steps, t_stop = self.schedules.next_due(s.step_count, s.time)
        if c.max_steps is not None:
            steps = min(steps, c.max_steps - s.step_count)
        s.advance(steps, c.t_end, t_stop)
        self.schedules.after_step(self)

    def _continues(self) -> bool:
        return self.ended_by is None

    @property
    def ended_by(self) -> str | None:
        """What ends the loop here: "steady", "max_steps", "t_end", or None (it goes on)."""
        c, s = self.control, self.solver
        if self.steady is not None and self.steady.steady is not None:
            return "steady"
        if c.max_steps is not None and s.step_count >= c.max_steps:
            return "max_steps"
        return None if s.time < c.t_end * (1 - 1e-12) else "t_end"

    def _final_frame(self) -> None:
        """A run that ended steady between output times: its last state as a checked frame."""
        if self.schedules.last_step.get("frames") != self.solver.step_count:
            self.schedules.run_named(("health", "frames"), self)

    def _open(self, fresh: bool) -> None:
        """The run's files (a resumed run keeps its diagnostics up to the checkpoint) and the schedules' phase."""
        s, c = self.solver, self.control
        self.schedules.start(s.step_count, s.time)
        self.steady = SteadyWatch(c.steady_window, c.steady_tolerance) if c.steady_window is not None else None
        if not self.write:
            return
        self.output.mkdir(parents=True, exist_ok=True)
        (self.output / RESOLVED_CASE).write_text(self.resolved_case, encoding="utf-8")
        self.description.write(self.output)
        self.log = DiagnosticsLog(self.output / DIAGNOSTICS, COLUMNS, resume_step=None if fresh else s.step_count)
        if not fresh and s.step_count % self.control.diagnostics_every == 0 and self.log.last_step != s.step_count:
            self.log.append(self.record())  # the checkpoint's row was cut off: the same state gives it again
        if self.steady is not None and not fresh:  # the rows so far, tested as an unbroken run tested them
            from rbcsph.output.files import read_diagnostics

            self.steady.load(read_diagnostics(self.output / DIAGNOSTICS))

    def _close(self, started: float, steps_at_start: int) -> None:
        self._run_seconds = time.perf_counter() - started
        self.wall_seconds += self._run_seconds
        for name, seconds in self.schedules.seconds.items():
            self.action_seconds[name] = self.action_seconds.get(name, 0.0) + seconds
        self.schedules.seconds = {}
        self._steps_this_run = self.solver.step_count - steps_at_start
        if self.log is not None:
            self.log.close()

    def _fail(self, error: Exception, started: float, steps_at_start: int) -> None:
        """Keep the last good checkpoint; record why the run ended and, for a blow-up,
        a frame of the failing state to look at."""
        self.status = "failed"
        self._close(started, steps_at_start)
        if not self.write:
            return
        summary = self.summary()
        summary["error"] = f"{type(error).__name__}: {error}"
        if isinstance(error, RunFailure):
            summary["failure"] = error.reason
            summary["failure_frame"] = str(self._write_failure_frame())
        write_json(self.output / SUMMARY, summary)

    # -- scheduled actions -------------------------------------------------------------------
    def record(self) -> dict:
        """One diagnostics row of the current state."""
        return self.diagnostics.record()

    def record_diagnostics(self) -> dict:
        """A diagnostics row: logged, shown, and checked for escaped particles."""
        row = self.record()
        if self.log is not None:
            self.log.append(row)
        if self.steady is not None:
            self.steady.add(row)
        if self.progress is not None:
            self.progress(row)
        if row["escaped"]:
            self._escaped(row)
        return row

    def _escaped(self, row: dict) -> None:
        """Fluid particles beyond a wall surface: fail the run, or (on_escape "warn") keep the
        first such row for the summary's warnings."""
        if self.health.on_escape == "fail":
            check_escapes(self)
        elif self.first_escape is None:
            self.first_escape = {"step": row["step"], "time": row["time"], "escaped": row["escaped"]}
            log.warning("%s", escape_message(self))

    def _write_failure_frame(self) -> Path:
        """The failing state as ``failure.vtu`` (ParaView), beside the good frames."""
        from rbcsph.output.vtu import write_state_frame

        path = self.output / "failure.vtu"
        try:
            write_state_frame(self.solver, path)
        except Exception as error:  # noqa: BLE001 - the report matters more than the frame
            log.warning("could not write %s: %s", path, error)
        return path

    # -- summary -----------------------------------------------------------------------------
    def summary(self) -> dict:
        from rbcsph.run.summary import run_summary

        return run_summary(self)

    def info(self, predict: bool = True) -> dict:
        """:func:`rbcsph.run.summary.run_info`; ``predict``: with the wall time predicted from
        a short measurement of this run's steps (the state is restored after it)."""
        from rbcsph.run.summary import run_info
        from rbcsph.run.timing import measure_run_cost

        return run_info(self, measure_run_cost(self) if predict else None)

    # -- checkpoints -------------------------------------------------------------------------
    def save_checkpoint(self, path=None) -> Path:
        path = Path(path) if path is not None else self.output / CHECKPOINT
        s = self.solver
        metadata = {"time": s.time, "step": s.step_count, "dt": s.dt, "dt_constraint": s.dt_constraint,
                    "wall_seconds": self.wall_seconds, "action_seconds": self.action_seconds,
                    "rbcsph_version": __version__,
                    "physics": self.description.physics, "physics_sha256": physics_hash(self.description.physics)}  # fmt: skip
        save_checkpoint(path, s.particles.state(), metadata)
        return path

    def load_checkpoint(self, path=None) -> None:
        path = Path(path) if path is not None else self.output / CHECKPOINT
        arrays, metadata = load_checkpoint(path)
        self._check_checkpoint(path, arrays, metadata)
        s = self.solver
        s.particles.load_state(arrays)
        s.time, s.step_count = metadata["time"], metadata["step"]
        s.dt, s.dt_constraint = metadata["dt"], metadata["dt_constraint"]
        self.wall_seconds = metadata["wall_seconds"]
        self.action_seconds = dict(metadata.get("action_seconds", {}))  # not in older checkpoints
        # The cell list must see the checkpoint's order; the rates came with it,
        # the predictions are rebuilt by the next kick.
        s.integrator.synchronise_predictions()
        s.cells.rebin(s.particles)

    def _check_checkpoint(self, path, arrays: dict, metadata: dict) -> None:
        """The checkpoint holds this run's particles and was written with the same physics."""
        expected = self.solver.particles.state()
        missing = sorted(set(expected) - set(arrays))
        if missing:
            raise DamagedFile(path, f"damaged checkpoint: no {', '.join(missing)} arrays")
        for name, values in expected.items():
            if arrays[name].shape != values.shape:
                raise DamagedFile(path, f"holds {arrays[name].shape[0]} particles ({name}), the case makes "
                                  f"{values.shape[0]}: it belongs to another case")  # fmt: skip
        written, now = metadata.get("physics"), self.description.physics
        if written is None or metadata.get("physics_sha256") == physics_hash(now):
            return
        for key in sorted(set(written) | set(now)):
            if written.get(key) != now.get(key):
                raise DamagedFile(path, f"written by a run with {key} = {written.get(key)!r}, the case now has "
                                  f"{now.get(key)!r}: a resumed run continues the same physics (start a new "
                                  f"run for new physics)")  # fmt: skip

