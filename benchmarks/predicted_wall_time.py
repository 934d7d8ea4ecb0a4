"""How well ``info`` predicts a run's wall time (not a test).

For each shipped case: ``python -m rbcsph info CASE --json`` (the prediction for the whole
run), then the run itself, cut to about ``--budget`` seconds of predicted wall time with
``run.max_steps`` so that every case fits in minutes (``--full`` runs them to t_end), and
the run's own ``wall_seconds`` (summary.json: the time loop with its outputs, not the
set-up or the end-of-run plots) against ``info``'s prediction for the same steps. One
thread each, one case at a time. Writes JSON.

    python benchmarks/predicted_wall_time.py [--budget 30] [--cases quickstart conduction] [--full] [--merge]

``--merge`` replaces only the rows of the cases run in an existing results file (a case
measured again on a quieter host). Each row records the host's load average around it.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).with_name("results")


def rbcsph(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rbcsph", *args], cwd=ROOT, capture_output=True, text=True,
                          check=True)  # fmt: skip


def info(case: Path, sets) -> dict:
    return json.loads(rbcsph("info", str(case), "--json", "--threads", "1", *sets).stdout)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", nargs="+", help="case names (default: every file in cases/)")
    parser.add_argument("--budget", type=float, default=30.0, help="predicted seconds per run (ignored with --full)")
    parser.add_argument("--full", action="store_true", help="run every case to its t_end")
    parser.add_argument("--output", type=Path, default=RESULTS / "predicted_wall_time.json")
    parser.add_argument("--merge", action="store_true", help="keep the other cases' rows of --output")
    args = parser.parse_args(argv)
    names = args.cases or sorted(p.stem for p in (ROOT / "cases").glob("*.toml"))
    rows = []
    for name in names:
        case = ROOT / "cases" / f"{name}.toml"
        load_before = os.getloadavg()[0]
        whole = info(case, [])
        sets = []
        if not args.full and whole["predicted_wall_seconds"] > args.budget:
            steps = max(100, int(whole["steps"] * args.budget / whole["predicted_wall_seconds"]))
            sets = ["--set", f"run.max_steps={steps}"]
        with tempfile.TemporaryDirectory() as folder:
            started = time.perf_counter()
            done = rbcsph("run", str(case), "--threads", "1", "--no-progress", "--out", f"{folder}/run", *sets)
            process_seconds = time.perf_counter() - started
            summary = json.loads((Path(folder) / "run" / "summary.json").read_text())
        # The run prints its own prediction just before its loop starts (same measurement as info).
        line = next(text for text in done.stdout.splitlines() if text.startswith("predicted wall time"))
        row = {"case": name, "particles": whole["particles"], "steps_whole_run": whole["steps"],
               "predicted_whole_run_seconds": whole["predicted_wall_seconds"], "steps_run": summary["steps"],
               "run_prediction": line, "wall_seconds": summary["wall_seconds"], "process_seconds": process_seconds,
               "status": summary["status"], "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
               "load_average_1min": [load_before, os.getloadavg()[0]]}  # fmt: skip
        fraction = summary["steps"] / whole["steps"]
        row["predicted_seconds_for_these_steps"] = whole["predicted_wall_seconds"] * fraction
        row["actual_over_predicted"] = summary["wall_seconds"] / row["predicted_seconds_for_these_steps"]
        rows.append(row)
        print(f"{name:20s} {whole['particles']:6d} particles, {summary['steps']:7d} of {whole['steps']} steps: "
              f"predicted {row['predicted_seconds_for_these_steps']:7.1f} s, took {summary['wall_seconds']:7.1f} s "
              f"(x{row['actual_over_predicted']:.2f}); whole run predicted {whole['predicted_wall_seconds'] / 60:.1f} min",
              flush=True)  # fmt: skip
    if args.merge and args.output.exists():
        measured = {row["case"] for row in rows}
        kept = [row for row in json.loads(args.output.read_text())["rows"] if row["case"] not in measured]
        rows = sorted(kept + rows, key=lambda row: row["case"])
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps({"budget_seconds": None if args.full else args.budget, "rows": rows}, indent=1)
                           + "\n")  # fmt: skip
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
