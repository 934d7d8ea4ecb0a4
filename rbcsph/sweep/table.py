"""The sweep's results: ``DIR/sweep.csv`` and ``DIR/sweep.json``, one row per member, written
atomically after every member that ends (rbcsph/output/files.py), so both are always whole.

Nu and Re are the means over the run's averaging window (``run.average_window`` of t_end),
or over the same last fraction of the time run by a member stopped early by ``run.max_steps``
(its ``nusselt_window_start`` then says from when; rbcsph/sweep/results.py).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

CSV, JSON = "sweep.csv", "sweep.json"
#: The columns after the member's name and its varied keys.
COLUMNS = ("status", "reason", "rayleigh", "prandtl", "particles", "fluid_particles", "steps", "time", "t_end",
           "ended_by", "wall_seconds", "nusselt_bottom", "nusselt_top", "nusselt_volume", "nusselt_window_start", "reynolds",
           "mach_max", "escaped_max", "exit_code", "action", "host", "process_seconds", "out", "overrides")


def flat(row: dict, keys: list[str]) -> dict:
    """A row with one column per varied key and the overrides as one ``;``-separated string."""
    varied = row.get("varied") or {}
    found = {"member": row.get("member")}
    found.update({key: varied.get(key) for key in keys})
    for column in COLUMNS:
        found[column] = row.get(column)
    found["overrides"] = ";".join(row.get("overrides") or [])
    return found


def csv_text(rows: list[dict], keys: list[str]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=["member", *keys, *COLUMNS], lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if v is None else v) for k, v in flat(row, keys).items()})
    return buffer.getvalue()


def write_tables(directory: Path, definition: dict, rows: list[dict]) -> tuple[Path, Path]:
    """``sweep.csv`` and ``sweep.json`` (the definition and the flat rows) in ``directory``."""
    from rbcsph.output.files import atomic_write_bytes, write_json

    keys = list(definition.get("vary", {}))
    directory = Path(directory)
    atomic_write_bytes(directory / CSV, csv_text(rows, keys).encode())
    write_json(directory / JSON, {"sweep": definition, "rows": [flat(row, keys) for row in rows]})
    return directory / CSV, directory / JSON


def counts(statuses) -> dict:
    """Members per status, in the order the progress display shows them."""
    found = {"completed": 0, "running": 0, "failed": 0, "interrupted": 0, "pending": 0}
    for status in statuses:
        found[status] = found.get(status, 0) + 1
    return found
