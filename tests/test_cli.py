"""Command line: every case runs, user errors are one line with exit code 2,
``info --json`` is valid JSON, render/plot delegate (in-process, see conftest)."""

import json
import math
import re
import sys
import types
from pathlib import Path

import pytest

from rbcsph.cli import _normalise, main
from rbcsph.config.case import load_case

ROOT = Path(__file__).resolve().parents[1]
CASES = sorted((ROOT / "cases").glob("*.toml"))
QUICKSTART = ROOT / "cases" / "quickstart.toml"
TINY = ["--set", "resolution.particles_per_height=12", "--set", "initial.settle_time=0.5"]
INFO_KEYS = ("rayleigh", "prandtl", "particles", "free_fall_time", "diffusion_time", "sound_speed", "dt", "steps",
             "predicted_wall_seconds", "measured_seconds_per_step")


@pytest.fixture
def no_taichi(monkeypatch):
    """Fail if the command would start Taichi (bad input must be caught before)."""

    def refuse(*args, **kwargs):
        raise AssertionError("init_taichi called")

    monkeypatch.setattr("rbcsph.config.runtime.init_taichi", refuse)


#: One case per code path runs in the default suite: the periodic and the walled 2-D cell, the
#: stiffened gas, real helium and 3-D walls; every shipped case runs under ``pytest -m slow``.
DEFAULT_CASES = {"quickstart", "rbc_ra1e6_box", "thesis_plumes", "helium_strong_nob", "rbc3d_cube"}


def test_every_case_file_loads():
    """Each shipped case validates (the schema and its cross-checks), without Taichi."""
    for path in CASES:
        assert load_case(path).name == path.stem


@pytest.mark.parametrize("path", [pytest.param(p, id=p.stem, marks=() if p.stem in DEFAULT_CASES else pytest.mark.slow)
                                  for p in CASES])  # fmt: skip
def test_every_case_runs(path, tmp_path, capsys):
    code = main([str(path), "--out", str(tmp_path), "--max-steps", "3", "--no-progress", *TINY])
    err = capsys.readouterr().err
    if code == 2 and "not available" in err:
        pytest.skip(err.strip())
    assert code == 0, err
    for name in ("diagnostics.csv", "summary.json", "checkpoint.npz", "case.resolved.toml"):
        assert (tmp_path / name).is_file(), name
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] == 3


def one_error_line(capsys, code):
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rbcsph: error: "), err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize(
    "extra, named",
    [
        (["--set", "cell.aspect=2"], "unknown key 'cell.aspect'"),
        (["--set", "plates.t_cold=-1"], "plates.t_cold: must be > 0"),
        (["--set", "run.t_end"], "expected section.key=value"),
    ],
)
def test_bad_case_is_one_line(extra, named, tmp_path, capsys, no_taichi):
    code = main([str(QUICKSTART), "--out", str(tmp_path), "--max-steps", "3", *extra])
    line = one_error_line(capsys, code)
    assert named in line and str(QUICKSTART) in line
    assert not any(tmp_path.iterdir())  # nothing written


def test_missing_file_is_one_line(tmp_path, capsys, no_taichi):
    missing = tmp_path / "missing.toml"
    assert "no such file" in one_error_line(capsys, main([str(missing)]))
    assert "no such file" in one_error_line(capsys, main(["info", str(missing), "--json"]))


def test_resume_without_checkpoint(tmp_path, capsys, no_taichi):
    assert "no checkpoint.npz" in one_error_line(capsys, main(["--resume", str(tmp_path)]))


@pytest.mark.parametrize("argv", [["--max-steps", "0"], ["--threads", "x"], ["--arch", "tpu"], ["--bogus"]])
def test_bad_arguments_exit_2(argv, capsys, no_taichi):
    assert main([str(QUICKSTART), *argv]) == 2
    assert "error:" in capsys.readouterr().err


def test_command_forms():
    assert _normalise(["a.toml", "--out", "x"]) == ["run", "a.toml", "--out", "x"]
    assert _normalise(["--out", "x", "a.toml"]) == ["run", "--out", "x", "a.toml"]
    assert _normalise(["--resume", "runs/a", "--max-steps", "9"])[0] == "resume"
    assert _normalise(["--threads", "2", "--resume=runs/a"])[0] == "resume"
    assert _normalise(["info", "a.toml"]) == ["info", "a.toml"]
    assert _normalise(["--version"]) == ["--version"]
    assert main(["--help"]) == 0


def test_info(capsys, monkeypatch):
    assert main(["info", str(QUICKSTART), "--json", *TINY]) == 0
    info = json.loads(capsys.readouterr().out)  # stdout holds nothing else
    assert all(key in info for key in INFO_KEYS)
    assert info["rayleigh"] == pytest.approx(1e4) and info["particles"] > 0 and info["steps"] > 0

    # Table and NaN handling on the same numbers, without a second set-up.
    info.update(rayleigh=math.nan, free_fall_time=math.inf, warnings=["too coarse"])

    class Stub:
        def __init__(self, case, **kwargs):
            pass

        def info(self):
            return dict(info)

    monkeypatch.setattr("rbcsph.build.build_simulation", Stub)
    assert main(["info", str(QUICKSTART), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["rayleigh"] is None and again["free_fall_time"] is None
    assert main(["info", str(QUICKSTART)]) == 0
    table = capsys.readouterr().out.splitlines()
    rows = table[:-1]
    assert table[-1] == "warning: too coarse" and len(rows) >= 14
    assert rows[0].startswith("case ") and any(row.startswith("particles ") for row in rows)
    assert len({re.search(r"  +(?=\S)", row).end() for row in rows}) == 1  # one value column

def test_render_and_plot_delegate(tmp_path, capsys, monkeypatch):
    calls = []
    render = types.ModuleType("rbcsph.output.movies")
    render.render_run = lambda out_dir, **kwargs: calls.append((out_dir, kwargs)) or [out_dir / "movie.mp4"]
    monkeypatch.setitem(sys.modules, "rbcsph.output.movies", render)
    assert main(["render", str(tmp_path), "--field", "velocity", "--every", "2", "--size", "640x360",
                 "--movie", "m.mp4"]) == 0
    assert calls == [(tmp_path, {"fields": ("velocity",), "every": 2, "size": (640, 360), "movie": "m.mp4"})]
    assert capsys.readouterr().out.strip() == str(tmp_path / "movie.mp4")

    monkeypatch.setitem(sys.modules, "rbcsph.output.plots", None)  # not written yet
    assert main(["plot", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("rbcsph: error: 'plot' is not available") and len(err.splitlines()) == 1
    assert main(["plot", str(tmp_path / "nothing")]) == 2
    assert "no such output folder" in capsys.readouterr().err


def test_too_narrow_periodic_cell_is_a_user_error(tmp_path, capsys):
    # Too narrow for a periodic cell list: caught in the set-up, before any kernel compiles.
    code = main([str(QUICKSTART), "--out", str(tmp_path), "--set", "cell.aspect_ratio=0.1", *TINY])
    err = capsys.readouterr().err
    assert code == 2 and "cell.aspect_ratio" in err and "three kernel supports" in err
    assert "Traceback" not in err


def test_run_failure_exits_1(tmp_path, capsys, monkeypatch):
    class Failing:
        """A Simulation whose time loop blows up (no Taichi involved)."""

        def __init__(self, case, output=None, **kwargs):
            self.output, self.write = Path(output), True
            self.control = types.SimpleNamespace(t_end=case.run.t_end, max_steps=case.run.max_steps)
            self.solver = types.SimpleNamespace(time=0.0, step_count=0)
            self.status = "created"

        def info(self):
            return {"case": "x", "particles": 1, "rayleigh": 1.0, "prandtl": 1.0, "dt": 1.0, "dt_constraint": "fixed",
                    "steps": 1, "predicted_wall_seconds": 1.0, "measured_seconds_per_step": 1e-3, "warnings": ["coarse"]}

        def run(self, progress=None, stop=None):
            self.output.mkdir(exist_ok=True)  # the CLI made it for its lock
            raise FloatingPointError("time step is nan")

        def summary(self):
            return {"status": self.status}

    monkeypatch.setattr("rbcsph.build.build_simulation", Failing)
    assert main([str(QUICKSTART), "--out", str(tmp_path / "run"), "--no-progress"]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "warning: coarse"
    assert err[1] == "rbcsph: run failed: FloatingPointError: time step is nan"
    assert str(tmp_path / "run") in err[2]  # (summary.json is Simulation.run's job: tests/test_failures.py)
