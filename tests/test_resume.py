"""Interrupt and resume: a resumed run equals the uninterrupted one bitwise.

The time loop is deterministic (serial counting sort, gather-only pair sums,
exact max/min reductions), a checkpoint holds every array that the next step
reads (including the rates of the last force evaluation), and the particles
keep their order through it; so the diagnostics CSV and the final state must
match to the last bit, not to a tolerance.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rbcsph.cli import main
from rbcsph.output.files import load_checkpoint, read_diagnostics_rows
from rbcsph.run.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
QUICKSTART = str(ROOT / "cases" / "quickstart.toml")
# Tiny cell; dt ~ 2.5e-4 s, so an output (and a checkpoint) every ~8 steps.
TINY = ["--set", "resolution.particles_per_height=12", "--set", "initial.settle_time=0.5",
        "--set", "output.interval=0.002", "--set", "output.diagnostics_every=5", "--set", "render.size=[320, 180]"]


def assert_same_state(a: Path, b: Path):
    arrays_a, meta_a = load_checkpoint(a / "checkpoint.npz")
    arrays_b, meta_b = load_checkpoint(b / "checkpoint.npz")
    assert sorted(arrays_a) == sorted(arrays_b)
    different = [k for k in arrays_a if not np.array_equal(arrays_a[k], arrays_b[k])]
    assert not different, f"arrays differ after resume: {different}"
    for key in ("time", "step", "dt", "dt_constraint"):
        assert meta_a[key] == meta_b[key], key


def interrupt_at(monkeypatch, step: int, number=signal.SIGINT):
    """Make the next Simulation.run signal this process at the record of ``step``."""
    original = Simulation.run

    def run(self, progress=None, stop=None):
        def hook(record):
            progress(record)
            if record["step"] == step:
                os.kill(os.getpid(), number)

        monkeypatch.setattr(Simulation, "run", original)  # once
        return original(self, progress=hook, stop=stop)

    monkeypatch.setattr(Simulation, "run", run)


def test_resume_is_bitwise(tmp_path, capsys, monkeypatch):
    a, b = tmp_path / "a", tmp_path / "b"
    # A: uninterrupted, through the progress-bar path (it only reads the records).
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert main([QUICKSTART, "--out", str(a), "--max-steps", "40", *TINY]) == 0
    monkeypatch.undo()
    assert [int(r["step"]) for r in read_diagnostics_rows(a / "diagnostics.csv")] == list(range(0, 41, 5))

    # B: 20 steps; resumed with --max-steps 40 (the total), interrupted at step 30; resumed again.
    assert main([QUICKSTART, "--out", str(b), "--max-steps", "20", "--no-progress", *TINY]) == 0
    handlers = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    interrupt_at(monkeypatch, 30)
    capsys.readouterr()
    assert main(["--resume", str(b), "--max-steps", "40", "--no-progress"]) == 130
    out, err = capsys.readouterr()
    assert "resuming" in out and "at step 20" in out
    assert f"resume with: python -m rbcsph --resume {b}" in err
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == handlers  # restored
    summary = json.loads((b / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == 30
    assert main(["--resume", str(b), "--no-progress"]) == 0  # max_steps = 40 kept in case.resolved.toml

    assert (a / "diagnostics.csv").read_bytes() == (b / "diagnostics.csv").read_bytes()
    assert_same_state(a, b)
    # Frames and live renders keep their series' phase through both resumes.
    for pattern in ("particles_*.vtu", "frames/*.png"):
        assert sorted(p.name for p in b.glob(pattern)) == sorted(p.name for p in a.glob(pattern)), pattern
    assert list(a.glob("frames/*.png"))
    summary = json.loads((b / "summary.json").read_text())
    assert summary["status"] == "completed"
    # Where the time went, summed over the three parts of the run: steps plus each action.
    split = summary["wall_seconds_split"]
    assert {"steps", "diagnostics", "checkpoint"} <= set(split) and min(split.values()) >= 0.0
    assert sum(split.values()) == pytest.approx(summary["wall_seconds"], rel=1e-9)


def test_sigterm_then_resume(tmp_path, capsys):
    out = tmp_path / "run"
    command = [sys.executable, "-m", "rbcsph", QUICKSTART, "--out", str(out), "--no-progress", *TINY,
               "--set", "run.t_end=60"]  # ~240 000 steps: still running when the signal comes
    with open(tmp_path / "log", "w") as log:
        process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, cwd=tmp_path)
    try:
        deadline = time.monotonic() + 120
        csv = out / "diagnostics.csv"
        while not (csv.exists() and len(csv.read_text().splitlines()) >= 4):
            assert process.poll() is None, (tmp_path / "log").read_text()
            assert time.monotonic() < deadline, "no diagnostics after 120 s"
            time.sleep(0.05)
        process.send_signal(signal.SIGTERM)
        code = process.wait(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    log = (tmp_path / "log").read_text()
    assert code == 143, log
    assert "interrupted at t = " in log and "Traceback" not in log
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    arrays, metadata = load_checkpoint(out / "checkpoint.npz")
    assert metadata["step"] == summary["steps"] >= 10 and arrays["position"].shape[0] == summary["particles"]

    target = (metadata["step"] // 5 + 2) * 5  # a record step (diagnostics_every = 5)
    capsys.readouterr()
    assert main(["--resume", str(out), "--max-steps", str(target), "--no-progress"]) == 0
    assert "completed: step" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] == target
    steps = [int(r["step"]) for r in read_diagnostics_rows(out / "diagnostics.csv")]
    assert steps == sorted(set(steps)) and steps[-1] == target  # no row twice after the resume


def test_a_run_ends_steady_where_a_resumed_one_does(tmp_path, capsys):
    """run.steady_window: the run ends at the first steady row, before t_end; a run stopped
    earlier (max_steps) and resumed ends at the same step, bitwise. The loose tolerance makes
    the tiny cell's first 0.05 s steady within ~160 steps (its Re changes by ~18 % there)."""
    a, b = tmp_path / "a", tmp_path / "b"
    steady = ["--set", "run.steady_window=0.05", "--set", "run.steady_tolerance=0.2", "--set", "run.t_end=10",
              "--set", "output.interval=0.02"]  # few frames: the frame at the steady end is one of them
    assert main([QUICKSTART, "--out", str(a), "--no-progress", *TINY, *steady]) == 0
    summary = json.loads((a / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["ended_by"] == "steady"
    assert summary["steady"] == {"window_seconds": 0.05, "tolerance": 0.2, "reached": True}
    assert summary["time"] < 0.1 and summary["average_window_start"] == pytest.approx(summary["time"] - 0.05)
    changes = summary["average_window_halves_changes"]
    out = capsys.readouterr().out
    assert max(abs(c) for c in changes.values()) < 0.2 and "at most" in out and "completed (steady): step" in out
    steps = summary["steps"]

    assert main([QUICKSTART, "--out", str(b), "--no-progress", "--max-steps", str(steps - 35), *TINY, *steady]) == 0
    assert json.loads((b / "summary.json").read_text())["ended_by"] == "max_steps"
    assert main(["--resume", str(b), "--max-steps", str(10 * steps), "--no-progress"]) == 0
    resumed = json.loads((b / "summary.json").read_text())
    assert resumed["ended_by"] == "steady" and resumed["steps"] == steps
    assert (a / "diagnostics.csv").read_bytes() == (b / "diagnostics.csv").read_bytes()
    assert_same_state(a, b)
    assert sorted(p.name for p in b.glob("particles_*.vtu")) == sorted(p.name for p in a.glob("particles_*.vtu"))
