"""The sweep's progress display: one line per member event with the counts done / running /
failed, on stderr (a sweep runs for hours in a terminal, a batch log or CI alike)."""

from __future__ import annotations

import sys

from rbcsph.sweep.table import counts


def _duration(seconds) -> str:
    if seconds is None:
        return "?"
    return f"{seconds:.3g} s" if seconds < 120 else f"{seconds / 60:.3g} min"


def describe(row: dict) -> str:
    """What became of a member, in a few words."""
    status, action = row["status"], row.get("action")
    if status == "completed" and action == "skip":
        return "completed before: kept"
    if status == "completed":
        nu = [row.get(k) for k in ("nusselt_bottom", "nusselt_top", "nusselt_volume")]
        numbers = ", Nu " + " / ".join(f"{v:.4g}" for v in nu) + " (bottom / top / volume)" if None not in nu else ""
        return f"completed in {_duration(row.get('process_seconds'))}, {row.get('steps')} steps{numbers}"
    return f"{status}: {row.get('reason') or 'no reason recorded'}"


class Display:
    """Prints ``sweep [2/6 done, 2 running, 1 failed] NAME: what happened``."""

    def __init__(self, state, names: list[str], stream=None):
        self.state, self.names, self.stream = state, names, stream or sys.stderr

    def counts(self) -> dict:
        return counts(self.state.members[name]["status"] for name in self.names)

    def line(self, name: str, text: str) -> None:
        c = self.counts()
        extra = f", {c['interrupted']} interrupted" if c["interrupted"] else ""
        print(f"sweep [{c['completed']}/{len(self.names)} done, {c['running']} running, {c['failed']} failed{extra}] "
              f"{name}: {text}", file=self.stream, flush=True)

    def started(self, name: str, info: dict) -> None:
        how = {"resume": "resuming from its checkpoint", "fresh-clear": "starting afresh (folder emptied)",
               "extend": "continuing from its checkpoint with a new run length"}
        self.line(name, f"{how.get(info.get('how'), 'started')} on {info.get('host')} (pid {info.get('pid')})")

    def finished(self, name: str, row: dict) -> None:
        self.line(name, describe(row))
