"""Blow-ups end in a clear message, exit code 1 and intact earlier outputs; the
same case and seed give bitwise the same diagnostics (for a given thread count;
one thread agrees with several to round-off); a SIGKILLed run resumes from its
last checkpoint to the uninterrupted result."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from rbcsph.cli import main
from rbcsph.errors import DamagedFile
from rbcsph.output.files import load_checkpoint, read_diagnostics_rows
from rbcsph.output.vtu import read_frames

ROOT = Path(__file__).resolve().parents[1]
QUICKSTART = str(ROOT / "cases" / "quickstart.toml")
TINY = ["--no-progress", "--set", "resolution.particles_per_height=12", "--set", "output.interval=0.01"]


def failed_run(tmp_path, capsys, *overrides):
    code = main([QUICKSTART, "--out", str(tmp_path), *TINY, *[a for o in overrides for a in ("--set", o)]])
    err = capsys.readouterr().err
    summary = json.loads((tmp_path / "summary.json").read_text())
    return code, err, summary


def assert_outputs_intact(directory: Path):
    assert read_diagnostics_rows(directory / "diagnostics.csv")  # the t = 0 record at least
    assert read_frames(directory)  # a valid particles.pvd
    arrays, metadata = load_checkpoint(directory / "checkpoint.npz")  # the last good state
    assert all(np.isfinite(arrays[k]).all() for k in ("position", "velocity", "entropy"))
    assert (directory / "failure.vtu").exists()  # the failing state, for inspection


def test_absurd_time_step_fails_clearly(tmp_path, capsys):
    # 7.6x the acoustic limit (3.3e-4 s at h/dr 2.2); at 6x (2e-3 s) the repulsive
    # core keeps this tiny cell running to t_end.
    code, err, summary = failed_run(tmp_path, capsys, "numerics.dt=2.5e-3", "run.t_end=0.5")
    assert code == 1
    assert "rbcsph: run failed: RunFailure:" in err and "Traceback" not in err
    assert "exceeds the acoustic limit" in err and "particle" in err and "step" in err
    assert summary["status"] == "failed" and summary["failure"] in ("escaped", "not_finite", "density", "mach")
    assert_outputs_intact(tmp_path)


def test_too_low_sound_speed_is_refused_before_set_up(tmp_path, capsys):
    """c = 5 U_ff (g L / c^2 = 0.8) used to blow up after a few hundred steps; the
    pre-flight check (rbcsph.build.preflight) now refuses it at once, naming the key.
    (A blow-up during the run, and what it leaves: test_absurd_time_step_fails_clearly.)"""
    code = main([QUICKSTART, "--out", str(tmp_path), *TINY, "--set", "numerics.sound_speed=0.35",
                 "--set", "numerics.lennard_jones=false"])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err[-1].startswith("rbcsph: error:") and "numerics.sound_speed" in err[-1]
    assert not (tmp_path / "checkpoint.npz").exists()


REPRO = [*TINY, "--set", "run.max_steps=60", "--set", "output.interval=0.002", "--set", "output.diagnostics_every=5",
         "--set", "initial.settle_time=0.5"]  # fmt: skip


def cli(*args, wait=True):
    """rbcsph in a fresh process, as a user runs it (the reproducibility contract)."""
    command = [sys.executable, "-m", "rbcsph", *args]
    if not wait:
        return subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return subprocess.run(command, capture_output=True, text=True, timeout=600).returncode


def test_same_seed_gives_identical_diagnostics_and_sigkill_resumes(tmp_path):
    """Run c is the same case and seed as a, in other processes, SIGKILLed and resumed on the
    way: its diagnostics equal a's bitwise, which shows both the reproducibility and the resume."""
    a, c = tmp_path / "a", tmp_path / "c"
    assert cli(QUICKSTART, "--out", str(a), *REPRO) == 0
    # SIGKILL: no handler runs; at most the data since the last output is lost.
    longer = [a if a != "run.max_steps=60" else "run.max_steps=100000" for a in REPRO]
    process = cli(QUICKSTART, "--out", str(c), *longer, wait=False)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        time.sleep(0.5)
        try:
            if load_checkpoint(c / "checkpoint.npz")[1]["step"] >= 30:
                break
        except (OSError, ValueError, KeyError, DamagedFile):  # not written yet, or half-way
            pass
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert load_checkpoint(c / "checkpoint.npz")[1]["step"] < 60
    assert cli("--resume", str(c), "--max-steps", "60", "--no-progress") == 0
    assert (c / "diagnostics.csv").read_bytes() == (a / "diagnostics.csv").read_bytes()
    assert json.loads((a / "summary.json").read_text())["git_commit"] == json.loads(
        (c / "summary.json").read_text())["git_commit"]  # fmt: skip
    # One thread runs the particle loops serially (no thread-pool dispatch): the same
    # physics, compiled differently, so equal to round-off rather than bitwise. (This
    # small case runs serial loops with any thread count: runtime.PARALLEL_MIN_PARTICLES.)
    d = tmp_path / "d"
    assert cli(QUICKSTART, "--out", str(d), *REPRO, "--threads", "1") == 0
    rows_a, rows_d = read_diagnostics_rows(a / "diagnostics.csv"), read_diagnostics_rows(d / "diagnostics.csv")
    assert len(rows_a) == len(rows_d) > 5
    for key in rows_a[0]:
        column_a = np.array([float(row[key]) for row in rows_a])
        column_d = np.array([float(row[key]) for row in rows_d])
        scale = np.max(np.abs(column_a))
        np.testing.assert_allclose(column_d, column_a, rtol=1e-8, atol=1e-8 * scale, err_msg=key)


def test_each_unphysical_state_is_named():
    """check_state names NaN, density, temperature, escape and Mach failures."""
    import pytest

    from rbcsph.config.case import load_case
    from rbcsph.run.health import RunFailure, check_state
    from rbcsph.build import build_simulation

    case = load_case(QUICKSTART, ["resolution.particles_per_height=12", "initial.settle_time=0.0"])
    sim = build_simulation(case, write=False)
    p = sim.solver.particles
    fluid = int(np.flatnonzero(p.get("kind") == 0)[0])
    check_state(sim)  # the initial state is healthy
    spacing = sim.geometry.spacings[-1]
    edits = {
        "not_finite": ("velocity", lambda v: v.__setitem__((fluid, 0), np.nan)),
        "density": ("density", lambda v: v.__setitem__(fluid, 0.1 * v[fluid])),
        "temperature": ("temperature", lambda v: v.__setitem__(fluid, 1e6)),
        "escaped": ("position", lambda v: v.__setitem__((fluid, -1), -2.0 * spacing)),
        "mach": ("velocity", lambda v: v.__setitem__((fluid, 0), 10.0 * sim.fluid.sound_speed)),
    }
    for reason, (name, edit) in edits.items():
        original = p.get(name)
        changed = original.copy()
        edit(changed)
        p.set(name, changed)
        with pytest.raises(RunFailure) as failure:
            check_state(sim)
        assert failure.value.reason == reason
        assert "particle" in str(failure.value) and "Likely cause" in str(failure.value)
        if reason == "escaped":  # the wall surface barrier is on by default: the hint says what to raise
            assert case.numerics.lennard_jones and "numerics.surface_barrier_range" in str(failure.value)
        p.set(name, original)
    check_state(sim)
    # The per-step time-step reduction notices NaN/Inf too (max() alone would drop NaN),
    # so a blown-up run stops at once instead of crawling to the next health check.
    integrator = sim.solver.integrator
    assert integrator.limits.fixed_dt is None and integrator.extrema()["non_finite"] == 0
    for name, value in (("velocity", np.nan), ("velocity", np.inf), ("density", np.nan)):
        original = p.get(name)
        changed = original.copy()
        changed[fluid] = value
        p.set(name, changed)
        assert integrator.extrema()["non_finite"] == 1
        with pytest.raises(FloatingPointError, match="1 fluid particles have a NaN or Inf"):
            integrator.time_step()
        p.set(name, original)


def test_plate_outside_the_eos_range_is_a_user_error(tmp_path, capsys):
    text = Path(QUICKSTART).read_text().replace("rayleigh = 1.0e4", "viscosity = 1e-6").replace(
        "prandtl = 0.71", "conductivity = 0.01").replace('eos = "linear"', 'eos = "quadratic_fit"')  # fmt: skip
    case = tmp_path / "fit.toml"
    case.write_text(text)
    assert main([str(case), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "plates.t_hot" in err[0] and "(4.75, 5.25) K" in err[0]


def test_an_escape_between_outputs_is_caught_at_the_next_diagnostics_row(tmp_path):
    """A particle moved into the bottom plate after the first diagnostics row (step 20),
    with no output time in the run, ends it at the next row (step 40) as a failure; with
    run.on_escape = "warn" the run completes and its summary says when it happened."""
    from rbcsph.config.case import load_case
    from rbcsph.run.health import RunFailure
    from rbcsph.build import build_simulation

    def push_into_plate(simulation):
        def progress(row):
            if row["step"] == 20:
                p = simulation.solver.particles
                position = p.get("position")
                position[int(np.flatnonzero(p.get("kind") == 0)[0]), -1] = -2.0 * simulation.geometry.spacing
                p.set("position", position)
        return progress

    overrides = ["resolution.particles_per_height=12", "run.max_steps=60", "output.interval=10.0",
                 "numerics.surface_barrier_range=0.0", "render.every=0"]  # fmt: skip
    failing = build_simulation(load_case(QUICKSTART, overrides), output=tmp_path / "fail")
    try:
        failing.run(progress=push_into_plate(failing))
    except RunFailure as failure:
        assert failure.reason == "escaped" and failing.solver.step_count == 40
    else:
        raise AssertionError("the escape was not caught")
    assert json.loads((tmp_path / "fail" / "summary.json").read_text())["status"] == "failed"
    warned = build_simulation(load_case(QUICKSTART, [*overrides, "run.on_escape=warn"]), output=tmp_path / "warn")
    summary = warned.run(progress=push_into_plate(warned))
    assert summary["status"] == "completed" and summary["escaped_max"] == 1
    assert any("left the cell" in warning and "step 40" in warning for warning in summary["warnings"])
