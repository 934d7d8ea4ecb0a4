"""Time to solution of every validation run (not a test): particle-steps, wall time, where it went.

Reads each study file of ``validation/results/`` twice: as it is in the working tree
("after") and as it was at ``--before`` (default ``fdcf10f~1``, the last commit before the
small-run work of docs/performance.md, "Small runs": steps fused into one launch). A run is
any object in a study file with ``particles``, ``steps`` and ``wall_seconds``; runs are
matched by study and name, and a run has a "before" only where it was run again since. ``wall_seconds`` is the run's own time loop, as its summary.json
records it, on whatever load the host had then; the cost per particle-step
(wall / (particles x steps)) compares runs that changed size. Where a run's summary
recorded ``wall_seconds_split`` (the scheduled actions' share of the loop), it is shown.
Prints a table and writes JSON.

    python benchmarks/time_to_solution.py [--before REV] [--markdown]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "validation" / "results"
RESULTS = Path(__file__).with_name("results")
BEFORE = "fdcf10f~1"


def runs_in(data, path: tuple = ()):
    """(name, row) of every run row in a study file's JSON, named by its path in the file."""
    if isinstance(data, dict):
        if all(isinstance(data.get(key), (int, float)) for key in ("particles", "steps", "wall_seconds")):
            yield "/".join(path), data
            return
        for key, value in data.items():
            yield from runs_in(value, (*path, str(key)))
    elif isinstance(data, list):
        for index, value in enumerate(data):
            label = value.get("run") or value.get("name") if isinstance(value, dict) else None
            yield from runs_in(value, (*path, str(label if label else index)))


def study_at(revision: str, name: str) -> dict | None:
    """A study file as it was at ``revision``; None where it did not exist."""
    shown = subprocess.run(["git", "show", f"{revision}:validation/results/{name}"], cwd=ROOT,
                           capture_output=True, text=True)  # fmt: skip
    return json.loads(shown.stdout) if shown.returncode == 0 else None


def cost(row: dict) -> float:
    """Microseconds per particle-step of a run row."""
    return 1e6 * row["wall_seconds"] / (row["particles"] * row["steps"])


def studies(before: str) -> list[tuple[str, dict, dict | None]]:
    """(name, results, the same results at BEFORE) of every study, and of every part of a
    study that is written in parts (validation/common.py: write_results), which at
    BEFORE may still have been a file of its own, <study>_<part>.json."""
    found = []
    for path in sorted(STUDIES.glob("*.json")):
        data = json.loads(path.read_text())
        if "parts" not in data:
            found.append((path.stem, data, study_at(before, path.name)))
            continue
        earlier = study_at(before, path.name) or {}
        for part, results in data["parts"].items():
            then = earlier.get("parts", {}).get(part) or study_at(before, f"{path.stem}_{part}.json")
            found.append((f"{path.stem}_{part}", results, then))
    return found


def rows(before: str) -> list[dict]:
    found = []
    for study, results, then_results in studies(before):
        after = dict(runs_in(results))
        earlier = dict(runs_in(then_results))  # runs_in(None) yields nothing
        for name, row in after.items():
            entry = {"study": study, "run": name, "particles": row["particles"], "steps": row["steps"],
                     "particle_steps": row["particles"] * row["steps"], "wall_seconds": row["wall_seconds"],
                     "microseconds_per_particle_step": cost(row), "git_commit": row.get("git_commit"),
                     "wall_seconds_split": row.get("wall_seconds_split")}  # fmt: skip
            then = earlier.get(name)
            if then and (then["wall_seconds"], then["steps"]) != (row["wall_seconds"], row["steps"]):  # re-run since
                entry["before"] = {"particles": then["particles"], "steps": then["steps"],
                                   "wall_seconds": then["wall_seconds"],
                                   "microseconds_per_particle_step": cost(then),
                                   "git_commit": then.get("git_commit")}  # fmt: skip
            found.append(entry)
    return found


def share(split: dict | None) -> str:
    """The time loop's split as percentages, largest first ("steps 93 %, diagnostics 5 %, ...")."""
    if not split:
        return ""
    total = sum(split.values()) or 1.0
    parts = sorted(split.items(), key=lambda item: -item[1])
    return ", ".join(f"{name} {100 * seconds / total:.0f} %" for name, seconds in parts if seconds >= 0.005 * total)


def by_study(found: list[dict]) -> list[dict]:
    """Each study's runs summed: particle-steps, wall time after and (for the runs that had a
    "before") before, and the time loop's split where the runs recorded one."""
    studies = {}
    for r in found:
        s = studies.setdefault(r["study"], {"study": r["study"], "runs": 0, "particle_steps": 0, "wall_seconds": 0.0,
                                            "matched": 0, "before_particle_steps": 0, "before_wall_seconds": 0.0,
                                            "after_matched_wall_seconds": 0.0, "after_matched_particle_steps": 0,
                                            "split": {}})  # fmt: skip
        s["runs"] += 1
        s["particle_steps"] += r["particle_steps"]
        s["wall_seconds"] += r["wall_seconds"]
        if r.get("before"):
            b = r["before"]
            s["matched"] += 1
            s["before_particle_steps"] += b["particles"] * b["steps"]
            s["before_wall_seconds"] += b["wall_seconds"]
            s["after_matched_particle_steps"] += r["particle_steps"]
            s["after_matched_wall_seconds"] += r["wall_seconds"]
        for name, seconds in (r["wall_seconds_split"] or {}).items():
            s["split"][name] = s["split"].get(name, 0.0) + seconds
    return list(studies.values())


def markdown(found: list[dict]) -> str:
    lines = ["| study | runs | particle-steps | wall after | µs per particle-step, before → after | "
             "where the time went |", "|---|---:|---:|---:|---|---|"]  # fmt: skip
    for s in by_study(found):
        after_cost = 1e6 * s["wall_seconds"] / s["particle_steps"]
        if s["matched"]:
            before_cost = 1e6 * s["before_wall_seconds"] / s["before_particle_steps"]
            matched_cost = 1e6 * s["after_matched_wall_seconds"] / s["after_matched_particle_steps"]
            costs = f"{before_cost:.2f} → {matched_cost:.2f} ({s['matched']} of {s['runs']} runs)"
        else:
            costs = f"{after_cost:.2f} (not re-run since, or no earlier file)"
        lines.append(f"| {s['study']} | {s['runs']} | {s['particle_steps'] / 1e6:,.0f} M | "
                     f"{s['wall_seconds'] / 60:,.1f} min | {costs} | {share(s['split'])} |")  # fmt: skip
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--before", default=BEFORE, help="git revision of the 'before' study files")
    parser.add_argument("--markdown", action="store_true", help="print the docs table instead of the summary")
    parser.add_argument("--output", type=Path, default=RESULTS / "time_to_solution.json")
    args = parser.parse_args(argv)
    found = rows(args.before)
    if args.markdown:
        print(markdown(found))
    else:
        for r in found:
            b = r.get("before")
            then = f"  before {b['wall_seconds']:8.0f} s ({b['microseconds_per_particle_step']:.2f} µs)" if b else ""
            print(f"{r['study']:>22} {r['run']:<34} {r['particle_steps'] / 1e6:9.1f} M particle-steps "
                  f"{r['wall_seconds']:8.0f} s ({r['microseconds_per_particle_step']:.2f} µs/ps){then}")
    total = sum(r["wall_seconds"] for r in found)
    print(f"{len(found)} runs, {sum(r['particle_steps'] for r in found) / 1e9:.2f} G particle-steps, "
          f"{total / 3600:.1f} h of one core's time loop", file=sys.stderr)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps({"before": args.before, "runs": found}, indent=1) + "\n")
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
