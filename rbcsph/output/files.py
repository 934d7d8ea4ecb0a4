"""Files of a run: atomic writes, the diagnostics CSV, checkpoints, summary.

Every file that a reader may open while the run goes on, or after it was
killed, is written to a temporary name in the same folder and renamed into
place (``os.replace`` is atomic on POSIX), so it is always either the old or
the new complete version. The CSV is appended line by line and flushed.
"""

from __future__ import annotations

import csv
import json
import math
import os
import tempfile
import zipfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from rbcsph.errors import DamagedFile

CHECKPOINT = "checkpoint.npz"
DIAGNOSTICS = "diagnostics.csv"
SUMMARY = "summary.json"


@contextmanager
def atomic_path(path):
    """A temporary file name beside ``path`` to write to; renamed onto ``path`` (after an
    fsync) when the block succeeds, removed when it fails."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(handle)
    try:
        yield Path(temporary)
        with open(temporary, "rb") as stream:
            os.fsync(stream.fileno())
        os.chmod(temporary, 0o644)  # mkstemp creates 0600; outputs are for everyone to read
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def atomic_write_bytes(path, data: bytes) -> None:
    with atomic_path(path) as temporary:
        temporary.write_bytes(data)


def write_json(path, data: dict) -> None:
    """Atomically write ``data`` as JSON (NumPy values converted; NaN kept as NaN)."""
    atomic_write_bytes(path, json.dumps(plain(data), indent=2).encode() + b"\n")


def plain(value, finite: bool = False):
    """A JSON-ready copy: NumPy scalars and arrays as Python numbers and lists, paths as
    strings; with ``finite``, NaN and infinities as None (strict JSON)."""
    if isinstance(value, dict):
        return {str(k): plain(v, finite) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [plain(v, finite) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, Path):
        return str(value)
    if finite and isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def save_checkpoint(path, arrays: dict, metadata: dict) -> None:
    """Atomically write particle arrays and JSON metadata into one ``.npz``."""
    import io

    buffer = io.BytesIO()
    np.savez(buffer, **arrays, __metadata__=np.frombuffer(json.dumps(plain(metadata)).encode(), np.uint8))
    atomic_write_bytes(path, buffer.getvalue())


#: What every checkpoint's metadata holds.
CHECKPOINT_METADATA = ("time", "step", "dt", "dt_constraint", "wall_seconds")


def load_checkpoint(path) -> tuple[dict, dict]:
    """(arrays, metadata) of a run's checkpoint; a damaged one raises DamagedFile naming it."""
    arrays, metadata = load_arrays(path)
    missing = [key for key in CHECKPOINT_METADATA if not isinstance(metadata, dict) or key not in metadata]
    if missing:
        raise DamagedFile(path, f"damaged checkpoint: its metadata lacks {', '.join(missing)}")
    return arrays, metadata


def load_arrays(path) -> tuple[dict, dict]:
    """(arrays, metadata) of a file of :func:`save_checkpoint`; DamagedFile if it is not one."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files if key != "__metadata__"}
            metadata = json.loads(bytes(data["__metadata__"]).decode())
    except FileNotFoundError:
        raise DamagedFile(path, "no such checkpoint") from None
    except KeyError:
        raise DamagedFile(path, "not an rbcsph checkpoint (no metadata)") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, UnicodeDecodeError) as error:
        raise DamagedFile(path, f"damaged or not a checkpoint ({type(error).__name__})") from None
    return arrays, metadata


class DiagnosticsLog:
    """``diagnostics.csv``: one row per record, flushed at once.

    Opening an existing log with ``resume_step`` keeps the rows up to that step
    (the checkpoint's) and drops later ones, which a resumed run rewrites.
    """

    def __init__(self, path, columns, resume_step: int | None = None):
        self.path = Path(path)
        self.columns = list(columns)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        kept = []
        if resume_step is not None and self.path.exists():
            kept = [row for row in read_diagnostics_rows(self.path) if int(row["step"]) <= resume_step]
        self.last_step = int(kept[-1]["step"]) if kept else None  # the last row kept
        text = ",".join(self.columns) + "\n" + "".join(self._format(row) for row in kept)
        atomic_write_bytes(self.path, text.encode())
        self._stream = self.path.open("a", newline="")

    def _format(self, row: dict) -> str:
        values = []
        for column in self.columns:
            value = row[column]
            values.append(repr(float(value)) if isinstance(value, (float, np.floating)) else str(value))
        return ",".join(values) + "\n"

    def append(self, row: dict) -> None:
        self._stream.write(self._format(row))
        self._stream.flush()

    def close(self) -> None:
        if not self._stream.closed:
            self._stream.close()


def read_diagnostics_rows(path) -> list[dict]:
    """The rows of a diagnostics CSV as dicts of strings.

    A last row cut off by a killed run (short, unparsable, or without its newline) is
    dropped: a resumed run rewrites it. Any other malformed line, or a file that is not
    a diagnostics CSV, raises DamagedFile naming the file and the line.
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise DamagedFile(path, "not a diagnostics CSV (not text)") from None
    lines = text.split("\n")
    header = next(csv.reader([lines[0]]), [])
    if "step" not in header or "time" not in header:
        raise DamagedFile(path, "not a diagnostics CSV (no step and time columns in its first line)")
    body = lines[1:-1]  # what follows the last newline is a row cut off, or nothing
    rows = []
    for number, line in enumerate(body, start=2):
        values = line.split(",")
        if len(values) != len(header) or not all(_is_number(v) for v in values):
            if number == len(body) + 1:  # the last row, cut off and then closed by a newline
                break
            raise DamagedFile(path, f"line {number} is not a row of {len(header)} numbers")
        rows.append(dict(zip(header, values)))
    return rows


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def read_diagnostics(path) -> dict[str, np.ndarray]:
    """The diagnostics CSV as a dict of float arrays, one per column."""
    rows = read_diagnostics_rows(path)
    if not rows:
        return {}
    return {key: np.array([float(row[key]) for row in rows]) for key in rows[0]}
