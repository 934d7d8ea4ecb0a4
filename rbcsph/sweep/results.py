"""A member's row of the sweep table, read on the worker from its folder (summary.json,
diagnostics.csv, log.txt) and its exit code, so that the client needs no shared file system.

Status: ``completed`` (exit 0), ``interrupted`` (exit 130 / 143, or killed by a signal:
resumable from the checkpoint), ``failed`` (exit 1 or 2, with the run's reason: the health
check's failure, the exception, or the CLI's error line).
"""

from __future__ import annotations

import math
import signal
from pathlib import Path

from rbcsph.sweep.member import INTERRUPTED_CODES, SUMMARY, Member, read_json

#: Columns taken from summary.json as they are.
SUMMARY_COLUMNS = ("rayleigh", "prandtl", "particles", "fluid_particles", "steps", "time", "t_end", "ended_by",
                   "wall_seconds", "mach_max", "escaped_max")
NUSSELT = ("nusselt_bottom", "nusselt_top", "nusselt_volume", "reynolds")
DEFAULT_WINDOW = 0.3  # rbcsph/config/schema.py: run.average_window


def _log_reason(member: Member) -> str | None:
    """The CLI's first ``rbcsph: ...`` line of the latest attempt in the member's log."""
    try:
        text = member.log.read_text(errors="replace")
    except OSError:
        return None
    attempt = text.rsplit("== rbcsph sweep:", 1)[-1]
    lines = [line for line in attempt.splitlines() if line.startswith("rbcsph: ")]
    return lines[0][len("rbcsph: "):] if lines else None


def _status(how: str, code: int | None, summary: dict, stopped: bool) -> tuple[str, str | None]:
    if how == "skip":
        return "completed", None
    if how == "conflict":
        return "failed", "the folder holds another run (its case.resolved.toml is not this member's case)"
    if how == "in-use":
        return "interrupted", "left alone: another rbcsph process holds the folder's lock"
    if how == "keep-failed":
        return "failed", summary.get("error") or summary.get("failure") or "failed before (--retry-failed reruns it)"
    if code == 0:
        return ("completed", None) if summary.get("status") == "completed" else (
            "failed", f"exit 0 but summary.json says {summary.get('status')!r}")
    if code in INTERRUPTED_CODES or code < 0:
        if stopped:
            return "interrupted", "stopped with the sweep"
        number = -code if code < 0 else {130: signal.SIGINT, 143: signal.SIGTERM}[code]
        return "interrupted", f"{signal.Signals(number).name} (exit {code})"
    return "failed", None


def _window_means(out: Path, summary: dict) -> dict:
    """Nu and Re over the summary's averaging window; for a run that stopped before it (max_steps),
    over the same last fraction of the time it ran, with the window's start in the row."""
    found = {name: summary.get(f"{name}_mean") for name in NUSSELT}
    found["nusselt_window_start"] = summary.get("average_window_start")
    if found["nusselt_bottom"] is not None or not (out / "diagnostics.csv").is_file():
        return found
    from rbcsph.output.files import read_diagnostics

    try:
        series = read_diagnostics(out / "diagnostics.csv")
    except Exception:  # noqa: BLE001 - a damaged CSV leaves the row without means, not the sweep
        return found
    if not series:
        return found
    t_end, start = summary.get("t_end"), summary.get("average_window_start")
    fraction = 1.0 - start / t_end if t_end and start is not None else DEFAULT_WINDOW
    begin = series["time"][-1] * (1.0 - fraction)
    window = series["time"] >= begin
    for name in NUSSELT:
        found[name] = float(series[name][window].mean())
    found["nusselt_window_start"] = float(begin)
    return found


def member_row(member: Member, how: str, code: int | None, seconds: float, host: str, stopped: bool = False) -> dict:
    """The row of one member after ``how`` (rbcsph/sweep/member.py's plan) ended with ``code``."""
    out = Path(member.out)
    summary = read_json(out / SUMMARY) or {}
    status, reason = _status(how, code, summary, stopped)
    if status == "failed" and reason is None:
        reason = summary.get("error") or summary.get("failure") if summary.get("status") == "failed" else None
        reason = reason or _log_reason(member) or f"exit {code}"
    row = {"member": member.name, "status": status, "reason": reason, "action": how, "exit_code": code,
           "host": host, "process_seconds": seconds, "out": member.out, "overrides": list(member.overrides),
           "varied": dict(member.varied)}
    if summary and how not in ("conflict", "in-use"):
        row.update({key: summary.get(key) for key in SUMMARY_COLUMNS})
        row.update(_window_means(out, summary))
    for key, value in list(row.items()):
        if isinstance(value, float) and not math.isfinite(value):
            row[key] = None
    return row
