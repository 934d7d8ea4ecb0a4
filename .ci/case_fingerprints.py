"""Bitwise fingerprints of every shipped case: the first steps' diagnostics.csv.

A refactoring must not change a single bit of what a case computes. This runs
each case in cases/ for a few steps (one thread, rendering off, a diagnostics row
every 10 steps) and records the SHA-256 of its diagnostics.csv (which holds
physics only, no wall-clock column); ``--compare`` checks a tree against a
recorded set.

    python .ci/case_fingerprints.py --record fingerprints.json [--steps 200]
    python .ci/case_fingerprints.py --compare fingerprints.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

def case_diagnostics(case: Path, steps: int, out: Path) -> str:
    """The text of the case's diagnostics.csv after ``steps`` steps."""
    command = [sys.executable, "-m", "rbcsph", "run", str(case), "--threads", "1", "--no-progress",
               "--max-steps", str(steps), "--out", str(out), "--set", "render.every=0",
               "--set", "output.diagnostics_every=10"]  # fmt: skip
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        raise RuntimeError(f"{case.name}: exit {result.returncode}\n{result.stdout[-2000:]}{result.stderr[-2000:]}")
    return (out / "diagnostics.csv").read_text()


def fingerprints(steps: int, workers: int) -> dict[str, dict]:
    cases = sorted((ROOT / "cases").glob("*.toml"))
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(workers) as pool:
        texts = pool.map(lambda case: case_diagnostics(case, steps, Path(tmp) / case.stem), cases)
        return {case.stem: {"sha256": hashlib.sha256(text.encode()).hexdigest(), "rows": text.count("\n") - 1,
                            "last_row": text.splitlines()[-1]} for case, text in zip(cases, texts)}  # fmt: skip


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--record", type=Path, help="write the fingerprints to this JSON file")
    mode.add_argument("--compare", type=Path, help="check against the fingerprints in this JSON file")
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    if args.record:
        found = fingerprints(args.steps, args.workers)
        args.record.write_text(json.dumps({"steps": args.steps, "cases": found}, indent=1) + "\n")
        print(f"{len(found)} cases recorded in {args.record}")
        return 0
    recorded = json.loads(args.compare.read_text())
    found = fingerprints(recorded["steps"], args.workers)
    differ = sorted(name for name in recorded["cases"].keys() | found.keys()
                    if recorded["cases"].get(name, {}).get("sha256") != found.get(name, {}).get("sha256"))  # fmt: skip
    for name in sorted(found):
        print(f"{name:22s} {'DIFFERS' if name in differ else 'bitwise equal'}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
