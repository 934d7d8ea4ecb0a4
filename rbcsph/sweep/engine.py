"""Run sweep members on a Dask cluster: submit one task per member, follow them, stop them cleanly.

SIGINT / SIGTERM sets a Dask ``Event`` that every running member task polls
(rbcsph/sweep/member.py): it sends its run SIGTERM, the run writes its checkpoint and
summary and exits 143, the task reports the member interrupted; members not started yet
return at once. A second signal stops waiting (a local cluster's workers then go down,
and their members still get SIGTERM: rbcsph/sweep/launch.py).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import queue
import signal
import threading
import time
import uuid

from rbcsph.sweep.cluster import connect
from rbcsph.sweep.member import Member, run_member

EXIT_SIGNAL = {signal.SIGINT: 130, signal.SIGTERM: 143}
POLL_SECONDS = 0.2


@dataclasses.dataclass
class EngineOptions:
    """How to run the members (``rbcsph sweep``'s options)."""

    threads: int = 1  # Taichi threads per member
    workers: int | None = None  # local cluster size (None: cores // threads)
    scheduler: str | None = None  # an existing cluster's address
    retry_failed: bool = False
    replace_other: bool = False  # a folder holding another run is emptied (validation/common.py)
    kernel_cache: str | None = None
    cwd: str | None = None  # the members' working directory (where it exists on the worker)


@dataclasses.dataclass
class Outcome:
    rows: dict  # member name -> row (rbcsph/sweep/results.py)
    signal: signal.Signals | None = None  # the signal that stopped the sweep

    @property
    def exit_code(self) -> int:
        if self.signal is not None:
            return EXIT_SIGNAL[self.signal]
        return 0 if all(row["status"] == "completed" for row in self.rows.values()) else 1


class Signals:
    """SIGINT / SIGTERM counted while the sweep runs (main thread only); old handlers restored."""

    def __init__(self):
        self.received, self.count, self._old = None, 0, {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for number in EXIT_SIGNAL:
                self._old[number] = signal.signal(number, self._handle)
        return self

    def _handle(self, number, frame):
        self.received = self.received or signal.Signals(number)
        self.count += 1

    def __exit__(self, *exc):
        for number, handler in self._old.items():
            signal.signal(number, handler)


def _failure_row(member: Member, future) -> dict:
    """The row of a task that did not return: a lost worker leaves a resumable folder."""
    if future.status == "cancelled":
        return {"member": member.name, "status": "interrupted", "reason": "cancelled", "out": member.out}
    error = future.exception()
    lost = type(error).__name__ in ("KilledWorker", "CommClosedError", "CancelledError")
    return {"member": member.name, "status": "interrupted" if lost else "failed",
            "reason": f"{type(error).__name__}: {error}", "out": member.out}


def _task_options(options: EngineOptions, connection, token: str) -> dict:
    return {"threads": options.threads, "retry_failed": options.retry_failed, "replace_other": options.replace_other,
            "kernel_cache": options.kernel_cache, "cwd": options.cwd or os.getcwd(),
            "environment": connection.environment, "stop_event": f"rbcsph-sweep-stop-{token}",
            "topic": f"rbcsph-sweep-{token}"}


def _follow(futures: dict, started: queue.SimpleQueue, signals: Signals, stop, on_start, on_finish, say) -> dict:
    """Wait for the tasks, passing starts and results on; returns the rows of all members."""
    rows, pending, stopping = {}, dict(futures), False
    while pending:
        for future in [f for f in pending if f.done()]:  # ends first: a worker's next start comes after them
            member = pending.pop(future)
            row = future.result() if future.status == "finished" else _failure_row(member, future)
            rows[member.name] = row
            on_finish(member.name, row)
        while not started.empty():
            message = started.get()
            on_start(message["member"], message)
        if signals.count and not stopping:
            stopping = True
            say(f"{signals.received.name}: stopping the members (each writes its checkpoint; again to abort)")
            stop.set()
        if signals.count > 1:
            say("aborting: not waiting for the members (each still writes its checkpoint)")
            for future, member in pending.items():
                future.cancel()
                rows[member.name] = {"member": member.name, "status": "interrupted", "reason": "aborted",
                                     "out": member.out}
                on_finish(member.name, rows[member.name])
            break
        time.sleep(POLL_SECONDS)
    return rows


def run_members(members: list[Member], options: EngineOptions, on_start=None, on_finish=None,
                say=print) -> Outcome:
    """Run ``members`` (each in its own process, on the cluster the options name) to their end or
    until a signal; ``on_start(name, info)`` and ``on_finish(name, row)`` follow them."""
    on_start = on_start or (lambda name, info: None)
    on_finish = on_finish or (lambda name, row: None)
    if not members:
        return Outcome({})
    from distributed import Event

    token = uuid.uuid4().hex[:12]
    with Signals() as signals, contextlib.ExitStack() as stack:
        connection = stack.enter_context(connect(options.scheduler, options.workers, options.threads, len(members),
                                                 say, cancelled=lambda: signals.count > 0))
        if connection is None:  # a signal while waiting for the cluster's first worker
            return Outcome({}, signals.received)
        client, task = connection.client, _task_options(options, connection, token)
        stop = Event(task["stop_event"], client=client)
        started = queue.SimpleQueue()
        client.subscribe_topic(task["topic"], lambda event: started.put(event[1]))
        futures = {}
        for i, member in enumerate(members):  # earlier members first
            future = client.submit(run_member, member.as_dict(), task, key=f"rbcsph-member-{token}-{i}",
                                   pure=False, priority=len(members) - i, resources=connection.resources)
            futures[future] = member
        rows = _follow(futures, started, signals, stop, on_start, on_finish, say)
    return Outcome(rows, signals.received)
