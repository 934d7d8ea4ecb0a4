"""One member of a sweep, run on a Dask worker as its own ``python -m rbcsph`` process.

Its folder is the source of truth (the client's state file is a record of it), so that a
re-run sweep, a rescheduled task or a study that lost its state decide the same way
(:func:`plan`): a completed run is kept, an interrupted one resumes from its checkpoint, a
failed one is kept unless failed runs are retried, an empty folder starts afresh, a run
that differs from the member only in how long it goes on (rbcsph.config.case.RUN_LENGTH_KEYS:
a later t_end, a steady criterion) is continued from its checkpoint with the member's
values, and a folder whose ``case.resolved.toml`` is another case is not touched.
Each member is a separate process (rbcsph/sweep/launch.py, which is ``rbcsph.cli.main``):
its own Taichi runtime, the CLI's exit codes, a checkpoint on SIGTERM. The folder holds
only what a single run writes; the member's console output goes to ``logs/NAME.log``
beside it (a fresh run refuses a folder with other files: rbcsph/run/directory.py).
"""

from __future__ import annotations

import dataclasses
import errno
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LOCK = ".rbcsph.lock"  # rbcsph/run/directory.py: held by a live run, not content
SUMMARY = "summary.json"  # rbcsph/output/files.py's names; not imported: keeps this module light
CHECKPOINT = "checkpoint.npz"
RESOLVED = "case.resolved.toml"
INTERRUPTED_CODES = (130, 143)  # SIGINT, SIGTERM (rbcsph/cli.py)
POLL_SECONDS = 1.0


@dataclasses.dataclass(frozen=True)
class Member:
    """A run of ``case`` with ``overrides`` (``"key=value"``) into the folder ``out``."""

    name: str
    case: str
    overrides: tuple[str, ...]
    out: str
    varied: tuple[tuple[str, str], ...] = ()  # (key, label) of the sweep's varied keys

    @property
    def log(self) -> Path:
        """The console output of every attempt, beside the run folder: ``PARENT/logs/NAME.log``."""
        out = Path(self.out)
        return out.parent / "logs" / f"{out.name}.log"

    def as_dict(self) -> dict:
        return {**dataclasses.asdict(self), "overrides": list(self.overrides), "varied": list(self.varied)}

    @classmethod
    def from_dict(cls, data: dict) -> Member:
        return cls(data["name"], data["case"], tuple(data["overrides"]), data["out"],
                   tuple(tuple(kv) for kv in data.get("varied", ())))


def read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _content(out: Path) -> list[Path]:
    """The folder's entries but the lock and the temporaries of killed atomic writes."""
    if not out.is_dir():
        return []
    return [p for p in out.iterdir() if p.name != LOCK and not (p.name.startswith(".") and p.name.endswith(".tmp"))]


def same_case(member: Member) -> bool:
    """Whether the folder's case.resolved.toml is the member's case with its overrides."""
    return run_length_changes(member) == {}


def run_length_changes(member: Member) -> dict | None:
    """The run-length keys in which the member's case differs from its folder's run
    (rbcsph.config.case.run_length_changes: ``{}`` the same case, None another case)."""
    from rbcsph.config.case import CaseError, load_case, run_length_changes as changes

    try:
        return changes(load_case(Path(member.out) / RESOLVED), load_case(member.case, member.overrides))
    except CaseError:
        return None


def plan(member: Member, retry_failed: bool, replace_other: bool = False) -> str:
    """What to do with the member's folder: ``skip`` (completed), ``keep-failed``, ``resume``,
    ``extend`` (resume with the member's run length), ``fresh`` (empty), ``fresh-clear``
    (emptied first) or ``conflict`` (another run's folder)."""
    out = Path(member.out)
    if not _content(out):
        return "fresh"
    changes = run_length_changes(member)
    if changes is None:
        return "fresh-clear" if replace_other else "conflict"
    status = (read_json(out / SUMMARY) or {}).get("status")
    if status == "completed" and not changes:
        return "skip"
    if status == "failed":
        return "fresh-clear" if retry_failed else "keep-failed"
    if not (out / CHECKPOINT).is_file():
        return "fresh-clear"
    return "extend" if changes else "resume"


def in_use(out: Path) -> bool:
    """Whether a live rbcsph process holds the folder's lock (an orphaned member, a user's run)."""
    import fcntl

    if not (out / LOCK).is_file():
        return False
    try:
        with open(out / LOCK, "r") as stream:
            fcntl.flock(stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(stream, fcntl.LOCK_UN)
    except FileNotFoundError:
        return False
    except OSError as error:
        return error.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES)
    return False


def command(member: Member, how: str, threads: int) -> list[str]:
    """The member's command line: a fresh run of the case or ``--resume`` of its folder
    (``extend``: with the member's run-length keys set)."""
    launch = [sys.executable, "-m", "rbcsph.sweep.launch"]
    engine = ["--threads", str(threads), "--no-progress"]
    if how in ("resume", "extend"):
        changes = run_length_changes(member) if how == "extend" else {}
        sets = [arg for key, value in changes.items() for arg in ("--set", f"{key}={_toml_literal(value)}")]
        return [*launch, "--resume", member.out, *engine, *sets]
    sets = [arg for override in member.overrides for arg in ("--set", override)]
    return [*launch, "run", member.case, "--out", member.out, *engine, *sets]


def _toml_literal(value) -> str:
    return json.dumps(value) if isinstance(value, str) else repr(value)


def kernel_cache(requested: str | None) -> str:
    """Taichi's offline cache for the members on this machine: the requested folder, else the
    worker's TI_OFFLINE_CACHE_FILE_PATH, else one folder per user in the local temp dir (per
    machine: a cache on a shared home could hold kernels built for another node's CPU)."""
    path = requested or os.environ.get("TI_OFFLINE_CACHE_FILE_PATH")
    if not path:
        path = str(Path(tempfile.gettempdir()) / f"rbcsph-ticache-{os.getuid()}")
    path = os.path.expanduser(path)
    os.makedirs(path, exist_ok=True)
    return path


def environment(options: dict) -> dict:
    """The member's environment: the worker's, with the variables that the sweep's own
    LocalCluster set restored to the client's values (``None``: unset), and the kernel cache."""
    env = dict(os.environ)
    for key, value in (options.get("environment") or {}).items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = str(value)
    # Taichi reads TI_<option> for every ti.init option not given (taichi/lang/misc.py, 1.7.4)
    env["TI_OFFLINE_CACHE_FILE_PATH"] = kernel_cache(options.get("kernel_cache"))
    env["PYTHONUNBUFFERED"] = "1"  # the log follows the run
    return env


def _clear(out: Path) -> None:
    """Empty a failed, half-started or replaced run's folder before a fresh start."""
    for path in _content(out):
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()


def _stopped(event) -> bool:
    """Whether the sweep asked its members to stop (also when its scheduler is gone)."""
    if event is None:
        return False
    try:
        return bool(event.is_set())
    except Exception:  # noqa: BLE001 - no scheduler: nobody is collecting this run any more
        return True


def _wait(process: subprocess.Popen, event) -> bool:
    """Wait for the member; SIGTERM it once the sweep is stopped. True if it was stopped so."""
    signalled = False
    while True:
        try:
            process.wait(timeout=POLL_SECONDS)
            return signalled
        except subprocess.TimeoutExpired:
            pass
        if not signalled and _stopped(event):
            process.send_signal(signal.SIGTERM)  # the CLI checkpoints and exits 143
            signalled = True


def _announce(options: dict, message: dict) -> None:
    """Tell the client that a member started (its progress display), if anyone listens."""
    topic = options.get("topic")
    if not topic:
        return
    try:
        from distributed import get_worker

        get_worker().log_event(topic, message)
    except Exception:  # noqa: BLE001 - outside a worker, or the scheduler is gone: display only
        pass


def _launch(member: Member, how: str, options: dict, event, host: str) -> tuple[int, bool]:
    """Run the member's process to its end; (exit code, whether the sweep stopped it)."""
    argv = command(member, how, int(options.get("threads", 1)))
    cwd = options.get("cwd")
    member.log.parent.mkdir(parents=True, exist_ok=True)
    with member.log.open("a") as log:
        log.write(f"== rbcsph sweep: {how} on {host} at {time.strftime('%Y-%m-%dT%H:%M:%S%z')}: {' '.join(argv)}\n")
        log.flush()
        process = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=environment(options),
                                   cwd=cwd if cwd and os.path.isdir(cwd) else None,
                                   start_new_session=True)  # a Ctrl-C in the client's terminal: via the event only
        _announce(options, {"member": member.name, "event": "started", "how": how, "host": host, "pid": process.pid})
        stopped = _wait(process, event)
    return process.returncode, stopped


def run_member(data: dict, options: dict) -> dict:
    """The Dask task: run (or keep, or resume) one member; returns its table row."""
    from rbcsph.sweep.results import member_row

    member, host = Member.from_dict(data), socket.gethostname()
    event = None
    if options.get("stop_event"):
        from distributed import Event

        event = Event(options["stop_event"])
        if _stopped(event):
            return {"member": member.name, "status": "interrupted", "reason": "the sweep stopped before it started",
                    "host": host}
    out = Path(member.out)
    if in_use(out):
        return member_row(member, "in-use", None, 0.0, host)
    how = plan(member, options.get("retry_failed", False), options.get("replace_other", False))
    if how in ("skip", "keep-failed", "conflict"):
        return member_row(member, how, None, 0.0, host)
    if how == "fresh-clear":
        _clear(out)
    started = time.perf_counter()
    code, stopped = _launch(member, how, options, event, host)
    return member_row(member, how, code, time.perf_counter() - started, host, stopped)
