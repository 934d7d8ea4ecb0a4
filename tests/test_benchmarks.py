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
