"""Run directories and hostile input (docs/robustness.md): every refusal is exit 2 with one
line naming the file or the key, a damaged file never gives a traceback, a run folder
belongs to one run, and a resumed run continues the same physics."""

import shutil
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from rbcsph.cli import main
from rbcsph.output.files import read_diagnostics_rows

ROOT = Path(__file__).resolve().parents[1]
QUICKSTART = str(ROOT / "cases" / "quickstart.toml")
#: The tiny cell of these tests: 8 particles per height, a diagnostics row every 2 steps,
#: an output (frame, checkpoint) every ~3 steps.
TINY = ["--no-progress", "--set", "resolution.particles_per_height=8", "--set", "initial.settle_time=0.5",
        "--set", "render.every=0", "--set", "output.interval=0.0015", "--set", "output.diagnostics_every=2"]


def tiny(out, *extra, steps=10):
    return main([QUICKSTART, "--out", str(out), "--max-steps", str(steps), *TINY, *extra])


def one_line_error(capsys, *needles) -> str:
    err = [line for line in capsys.readouterr().err.splitlines() if not line.startswith(("warning:", "I ", "W "))]
    assert len(err) == 1 and err[0].startswith("rbcsph") and "Traceback" not in err[0], err
    for needle in needles:
        assert needle in err[0], (needle, err[0])
    return err[0]


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A tiny finished run (10 steps) to copy and damage."""
    out = tmp_path_factory.mktemp("finished") / "run"
    assert tiny(out) == 0
    return out


@pytest.fixture
def copy(finished, tmp_path):
    target = tmp_path / "run"
    shutil.copytree(finished, target)
    return target


# -- a run directory belongs to one run ---------------------------------------------------
def test_out_holding_another_run_is_refused_unless_overwrite(copy, capsys):
    capsys.readouterr()
    assert tiny(copy) == 2
    one_line_error(capsys, str(copy), "holds another run", "--overwrite", "--resume")
    (copy / "old.txt").write_text("of the old run")
    assert tiny(copy, "--overwrite", steps=4) == 0
    assert not (copy / "old.txt").exists() and len(read_diagnostics_rows(copy / "diagnostics.csv")) == 3


@pytest.mark.parametrize("out", ["", "file", "/proc/rbcsph-test"], ids=["empty", "a file", "unwritable"])
def test_unusable_out_is_refused_before_set_up(out, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("rbcsph.config.runtime.init_taichi", lambda *a, **k: pytest.fail("set-up started"))
    if out == "file":
        out = tmp_path / "file"
        out.write_text("not a folder")
    assert main([QUICKSTART, "--out", str(out), *TINY]) == 2
    one_line_error(capsys, "rbcsph: error:")


def test_a_second_writer_is_refused_and_a_dead_holder_is_not(tmp_path, capsys):
    out = tmp_path / "run"
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time\nfrom rbcsph.run.directory import RunLock\n"
                               f"with RunLock({str(out)!r}):\n    print('held', flush=True)\n    time.sleep(600)"],
                              stdout=subprocess.PIPE, text=True, cwd=ROOT)  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        assert tiny(out) == 2
        one_line_error(capsys, "in use by another rbcsph run", f"pid {holder.pid}")
    finally:
        holder.kill()
        holder.wait()
    assert tiny(out, steps=2) == 0  # the killed holder's lock is stale: the kernel released it


# -- files read back ------------------------------------------------------------------------
def _zip_without(path: Path, member: str) -> None:
    with zipfile.ZipFile(path) as source:
        kept = {name: source.read(name) for name in source.namelist() if name != member}
    with zipfile.ZipFile(path, "w") as target:
        for name, data in kept.items():
            target.writestr(name, data)


DAMAGES = {
    "truncated": lambda p: p.write_bytes(p.read_bytes()[: p.stat().st_size // 2]),
    "random bytes": lambda p: p.write_bytes(np.random.default_rng(1).bytes(4096)),
    "empty": lambda p: p.write_bytes(b""),
    "no metadata": lambda p: _zip_without(p, "__metadata__.npy"),
    "no positions": lambda p: _zip_without(p, "position.npy"),
}


@pytest.mark.parametrize("damage", DAMAGES)
def test_a_damaged_checkpoint_is_named(damage, copy, capsys):
    DAMAGES[damage](copy / "checkpoint.npz")
    capsys.readouterr()
    assert main(["--resume", str(copy), "--max-steps", "12", "--no-progress"]) == 2
    one_line_error(capsys, "checkpoint.npz")


def test_a_checkpoint_of_other_physics_is_refused(copy, tmp_path, capsys):
    capsys.readouterr()
    assert main(["--resume", str(copy), "--max-steps", "12", "--no-progress", "--set", "plates.t_hot=306"]) == 2
    one_line_error(capsys, "checkpoint.npz", "plates.t_hot")
    other = tmp_path / "other"
    assert tiny(other, "--set", "resolution.particles_per_height=10", steps=2) == 0
    shutil.copy(other / "checkpoint.npz", copy / "checkpoint.npz")
    capsys.readouterr()
    assert main(["--resume", str(copy), "--max-steps", "12", "--no-progress"]) == 2
    one_line_error(capsys, "checkpoint.npz", "another case")


def test_a_cut_off_csv_row_is_repaired_and_stale_temporaries_go(finished, tmp_path, capsys):
    """Killed mid-row: the resumed run drops the cut-off row and ends with the same
    diagnostics, to the last bit, as a run that was never stopped."""
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    assert tiny(whole, steps=6) == 0
    assert tiny(cut, steps=4) == 0
    csv = cut / "diagnostics.csv"
    csv.write_bytes(csv.read_bytes()[:-7])  # the last row loses its end (and its newline)
    stale = cut / ".particles_00009.vtu.abc.tmp"
    stale.write_text("left by a killed write")
    capsys.readouterr()
    assert main(["--resume", str(cut), "--max-steps", "6", "--no-progress"]) == 0
    assert not stale.exists()
    assert csv.read_bytes() == (whole / "diagnostics.csv").read_bytes()


# -- interruptions and hopeless runs ----------------------------------------------------------
def test_sigterm_during_set_up_is_one_line(tmp_path):
    """SIGTERM while the cell is being set up (Taichi started, kernels compiling, a long
    settling run to come): exit 143 and one line, nothing half-written to resume."""
    out = tmp_path / "run"
    process = subprocess.Popen([sys.executable, "-m", "rbcsph", QUICKSTART, "--out", str(out), *TINY,
                                "--set", "initial.settle_time=1000"], cwd=ROOT, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)  # fmt: skip
    lines = []
    for line in process.stderr:  # Taichi's start line: the set-up is under way
        lines.append(line)
        if "Starting on arch" in line:
            break
    process.send_signal(signal.SIGTERM)
    lines += process.stderr.readlines()
    assert process.wait(timeout=120) == 143
    assert lines[-1].strip() == "rbcsph: interrupted (SIGTERM) during set-up; nothing to resume", lines
    assert not (out / "checkpoint.npz").exists()


HOPELESS = {
    "cell.height=1e300": "cell.height",
    "numerics.sound_speed=1e300": "numerics.sound_speed",
    "numerics.sound_speed=1e-300": "numerics.sound_speed",
    "fluid.rayleigh=1e-300": "fluid.rayleigh",
    "fluid.prandtl=1e300": "fluid.prandtl",
    "fluid.heat_capacity=1e-300": "fluid.heat_capacity",
    "fluid.density=1e300": "fluid.density",
    "initial.amplitude=1000": "initial.amplitude",
    "numerics.sound_speed=0.05": "numerics.sound_speed",
    "cell.height=1e-300": "cell.height",
    "resolution.particles_per_height=2000": "resolution.particles_per_height",
}


@pytest.mark.parametrize("override", HOPELESS)
def test_values_that_cannot_run_are_refused_naming_the_key(override, tmp_path, capsys):
    extra = ["--set", override] + (["--set", "cell.aspect_ratio=64"] if "particles_per_height" in override else [])
    assert main([QUICKSTART, "--out", str(tmp_path / "run"), *TINY, *extra]) == 2
    one_line_error(capsys, "rbcsph: error:", HOPELESS[override])


def test_memory_limit(tmp_path, capsys):
    assert tiny(tmp_path / "run", "--max-memory", "0.01") == 2
    one_line_error(capsys, "--max-memory", "resolution.particles_per_height")


@pytest.mark.parametrize("source", ["/dev/zero", "big"])
def test_a_case_file_is_read_with_a_bound(source, tmp_path, capsys):
    if source == "big":
        source = tmp_path / "big.toml"
        source.write_text("# padding\n" * 200_000)
    assert main([str(source), "--out", str(tmp_path / "run")]) == 2
    one_line_error(capsys, str(source))


def test_usage_errors_are_one_line(capsys):
    for argv in (["run"], ["run", QUICKSTART, "--frobnicate"], ["render", "x", "--size", "0x0"], ["resume"]):
        assert main(argv) == 2
        one_line_error(capsys)


def test_render_options_are_checked_before_rendering(finished, capsys):
    assert main(["render", str(finished), "--movie", "/proc/rbcsph.mp4"]) == 2
    one_line_error(capsys, "--movie")


def test_liquid_helium_is_refused_with_its_saturation_temperature():
    from rbcsph.build.fluid import build_fluid
    from rbcsph.config.case import load_case
    from rbcsph.fluids.model import FluidError

    case = load_case(ROOT / "cases" / "helium_5K.toml", ["plates.t_hot=4.1", "plates.t_cold=4.0"])
    with pytest.raises(FluidError, match=r"plates.t_cold.*liquid helium.*T_sat = 4\.2"):
        build_fluid(case)


# -- damage anything: an answer, never a traceback or a hang -------------------------------------------
FILES = ("checkpoint.npz", "diagnostics.csv", "particles.pvd", "particles_00000.vtu", "run.json", "case.resolved.toml")


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@example(name="particles_00000.vtu", how="truncate", where=0.0, command="render")  # meshio exits on an empty file
@given(name=st.sampled_from(FILES), how=st.sampled_from(["truncate", "flip", "delete"]),
       where=st.floats(0.0, 1.0), command=st.sampled_from(["resume", "plot", "render"]))  # fmt: skip
def test_damaged_run_directories_get_an_answer(finished, tmp_path_factory, capsys, name, how, where, command):
    run = tmp_path_factory.mktemp("fuzz") / "run"
    shutil.copytree(finished, run)
    path = run / name
    data = path.read_bytes()
    cut = int(where * len(data))
    if how == "truncate":
        path.write_bytes(data[:cut])
    elif how == "flip":
        path.write_bytes(data[:cut] + bytes([data[cut] ^ 0xFF]) + data[cut + 1:] if cut < len(data) else data[:-1])
    else:
        path.unlink()
    argv = {"resume": ["--resume", str(run), "--max-steps", "12", "--no-progress"], "plot": ["plot", str(run)],
            "render": ["render", str(run), "--size", "160x90", "--field", "temperature"]}[command]  # fmt: skip
    capsys.readouterr()
    code = main(argv)
    err = capsys.readouterr().err
    if command == "render" and "rendering is not available" in err:
        return
    assert code in (0, 2), err
    assert "Traceback" not in err
    if code == 2:
        assert len([line for line in err.splitlines() if line.startswith("rbcsph")]) == 1, err
