"""The sweep's own state: ``DIR/sweep_state.json``, which members, their overrides, status and row.

Written atomically (rbcsph/output/files.py) by the client after every change, so that it is
always one complete version. It is a record: what to do with a member is decided from its
folder (rbcsph/sweep/member.py); the state refuses, before anything starts, a sweep that
would reuse a member's folder with other overrides.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from rbcsph.sweep.member import Member
from rbcsph.sweep.spec import SweepError

STATE = "sweep_state.json"
FORMAT = 1
STATUSES = ("pending", "running", "completed", "failed", "interrupted")


class SweepState:
    """The members of a sweep folder (this sweep's and those of earlier sweeps into it)."""

    def __init__(self, path: Path, data: dict):
        self.path, self.data = Path(path), data

    @classmethod
    def open(cls, directory: Path, definition: dict, members: list[Member]) -> SweepState:
        """The folder's state with this sweep's members added; a member name already recorded
        with other overrides or another case is a SweepError (exit 2)."""
        path = Path(directory) / STATE
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            data = {"format": FORMAT, "members": {}}
        except (OSError, ValueError) as exc:
            raise SweepError(f"{path}: damaged sweep state ({exc}); move it away to start the sweep anew") from None
        known = data.setdefault("members", {})
        for member in members:
            old = known.get(member.name)
            if old is not None and (old["overrides"] != list(member.overrides) or old["case"] != member.case):
                raise SweepError(f"{member.out}: this folder holds member {member.name} of another sweep "
                                 f"({old['case']} with {' '.join(old['overrides'])}); use another --out")
        data.update(format=FORMAT, sweep=definition, updated=time.strftime("%Y-%m-%dT%H:%M:%S%z"))
        for member in members:
            entry = known.setdefault(member.name, {"status": "pending", "attempts": 0})
            entry.update(case=member.case, overrides=list(member.overrides), out=member.out,
                         varied=dict(member.varied))
            if entry["status"] == "running":  # the client that ran it is gone; its folder says how far it got
                entry["status"] = "interrupted"
        return cls(path, data)

    @property
    def members(self) -> dict:
        return self.data["members"]

    def mark_running(self, name: str, info: dict) -> None:
        entry = self.members[name]
        entry.update(status="running", host=info.get("host"), action=info.get("how"),
                     attempts=entry.get("attempts", 0) + 1, started=time.strftime("%Y-%m-%dT%H:%M:%S%z"))

    def record(self, name: str, row: dict) -> None:
        """A member's finished attempt: its status, exit code, reason and table row."""
        entry = self.members[name]
        entry.update(status=row["status"], exit_code=row.get("exit_code"), reason=row.get("reason"),
                     action=row.get("action"), row=row, finished=time.strftime("%Y-%m-%dT%H:%M:%S%z"))

    def rows(self, names: list[str]) -> list[dict]:
        """The table rows of ``names`` (a member not run yet: its overrides and status)."""
        found = []
        for name in names:
            entry = self.members[name]
            row = dict(entry.get("row") or {"member": name, "out": entry["out"], "overrides": entry["overrides"],
                                             "varied": entry["varied"]})
            row["status"] = entry["status"]
            found.append(row)
        return found

    def save(self) -> None:
        from rbcsph.output.files import write_json

        self.data["updated"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        write_json(self.path, self.data)
