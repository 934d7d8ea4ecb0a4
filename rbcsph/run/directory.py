"""A run directory belongs to one run: the checks before a run writes, and its lock.

* :func:`check_output` refuses, before any set-up, an output path that is empty,
  a file, not writable, or a folder that holds another run (unless ``overwrite``,
  which empties it, or a resume, which continues it);
* :class:`RunLock` is an advisory ``flock`` on ``DIR/.rbcsph.lock``, held for the
  run: a second writer is refused and told who holds it. The kernel drops the lock
  with its process however that ends, so a lock left by a killed run is stale by
  construction and taken over;
* :func:`remove_temporaries` deletes the ``.*.tmp`` files an atomic write leaves
  when its process is killed.

See docs/robustness.md for what rbcsph promises about run directories.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import shutil
import socket
import tempfile
import time
from pathlib import Path

from rbcsph.errors import UserError

LOCK_FILE = ".rbcsph.lock"
#: The files that mark a folder as a run directory.
RUN_MARKERS = ("case.resolved.toml", "checkpoint.npz", "diagnostics.csv", "summary.json", "run.json")


def check_output(directory, *, overwrite: bool = False, resume: bool = False) -> Path:
    """The output folder of a new run (or of a resumed one), refused with a UserError if unusable."""
    if directory is None or str(directory).strip() == "":
        raise UserError("--out: the output folder is an empty path")
    path = Path(directory).expanduser()
    if path.exists() and not path.is_dir():
        raise UserError(f"{path}: the output folder is a file")
    if not resume and path.is_dir() and any(entry.name != LOCK_FILE for entry in path.iterdir()):
        if not overwrite:
            what = "another run" if any((path / name).exists() for name in RUN_MARKERS) else "other files"
            raise UserError(f"{path}: holds {what}; give --overwrite to replace it, --resume {path} to continue "
                            f"it, or another --out")  # fmt: skip
    _check_writable(path)
    return path


def _check_writable(path: Path) -> None:
    try:
        path.mkdir(parents=True, exist_ok=True)
        handle, probe = tempfile.mkstemp(dir=path, prefix=".probe.", suffix=".tmp")
        os.close(handle)
        os.unlink(probe)
    except OSError as error:
        raise UserError(f"{path}: cannot write there ({error.strerror or error})") from None


def clear(path: Path) -> None:
    """Empty a run directory (``--overwrite``), keeping the lock file that the caller holds."""
    for entry in path.iterdir():
        if entry.name == LOCK_FILE:
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


def remove_temporaries(path: Path) -> list[Path]:
    """Delete the ``.*.tmp`` files of killed atomic writes in ``path`` and its frames folder."""
    removed = []
    for folder in (path, path / "frames"):
        if folder.is_dir():
            for entry in folder.glob(".*.tmp"):
                entry.unlink(missing_ok=True)
                removed.append(entry)
    return removed


class RunLock:
    """The advisory lock of one run directory, held from set-up to exit (a context manager).

    Re-entrant within a process: the CLI takes it before set-up and ``Simulation.run``
    takes it again, as a Python caller's run must.
    """

    _held: dict[str, list] = {}  # resolved path -> [file object, depth]

    def __init__(self, directory):
        self.directory = Path(directory)
        self.key = str(self.directory.resolve())

    def __enter__(self):
        held = RunLock._held.get(self.key)
        if held is not None:
            held[1] += 1
            return self
        self.directory.mkdir(parents=True, exist_ok=True)
        stream = open(self.directory / LOCK_FILE, "a+")
        try:
            fcntl.flock(stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            stream.close()
            if error.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise UserError(f"{self.directory}: in use by another rbcsph run ({self._holder()})") from None
            raise UserError(f"{self.directory}: cannot lock it ({error.strerror or error})") from None
        stream.seek(0)
        stream.truncate()
        stream.write(json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                                 "since": time.strftime("%Y-%m-%d %H:%M:%S")}) + "\n")  # fmt: skip
        stream.flush()
        RunLock._held[self.key] = [stream, 1]
        return self

    def _holder(self) -> str:
        try:
            holder = json.loads((self.directory / LOCK_FILE).read_text())
            return f"pid {holder['pid']} on {holder['host']}, since {holder['since']}"
        except (OSError, ValueError, KeyError, TypeError):
            return "holder unknown"

    def __exit__(self, *exc):
        held = RunLock._held[self.key]
        held[1] -= 1
        if held[1] == 0:
            del RunLock._held[self.key]
            held[0].close()  # closing the file releases the flock
        return False
