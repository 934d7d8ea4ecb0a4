"""The benchmark scripts run (speed itself is measured in benchmarks/, not here)."""

import json
import subprocess
import sys
from pathlib import Path

BENCHMARKS = Path(__file__).parents[1] / "benchmarks"


def test_throughput_quick_runs(tmp_path):
    output = tmp_path / "throughput.json"
    result = subprocess.run(
        [sys.executable, str(BENCHMARKS / "throughput.py"), "--quick", "--output", str(output)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    report = json.loads(output.read_text())
    (run,) = report["runs"]
    assert run["particle_steps_per_second"] > 0 and run["neighbours_per_particle"] > 10


def test_time_to_solution_reads_every_study_file(tmp_path):
    output = tmp_path / "time_to_solution.json"
    result = subprocess.run([sys.executable, str(BENCHMARKS / "time_to_solution.py"), "--markdown", "--output",
                             str(output)], capture_output=True, text=True, timeout=120)  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    runs = json.loads(output.read_text())["runs"]
    studies = set()  # a study file's name, or <name>_<part> for each part of a study written in parts
    for path in (BENCHMARKS.parent / "validation" / "results").glob("*.json"):
        parts = json.loads(path.read_text()).get("parts")
        studies |= {f"{path.stem}_{part}" for part in parts} if parts else {path.stem}
    assert {r["study"] for r in runs} <= studies and len(runs) > 10
    for r in runs:
        assert r["microseconds_per_particle_step"] == 1e6 * r["wall_seconds"] / (r["particles"] * r["steps"])
    assert "| study | runs |" in result.stdout
