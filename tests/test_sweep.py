"""``rbcsph sweep``: the grid and its checks, a LocalCluster sweep that survives a killed
member and a SIGTERM, and a sweep against a real ``dask scheduler`` / ``dask worker``.

Members are the quick start at 8 particles per height with a step limit (a few seconds
each); every sweep runs as ``python -m rbcsph sweep`` in its own process, as a user runs it.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rbcsph.cli import main
from rbcsph.output.files import read_diagnostics_rows
from rbcsph.sweep import spec
from rbcsph.sweep.member import Member, plan
from rbcsph.sweep.state import SweepState

ROOT = Path(__file__).resolve().parents[1]
QUICKSTART = str(ROOT / "cases" / "quickstart.toml")
TINY = ["resolution.particles_per_height=8", "render.every=0", "output.interval=0.05", "output.write_walls=false"]
SETS = [a for o in TINY for a in ("--set", o)]


def sweep_command(out, *extra):
    return [sys.executable, "-m", "rbcsph", "sweep", QUICKSTART, "--out", str(out), *SETS, *extra]


def one_error_line(capsys, code):
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    return err


# -- the grid ----------------------------------------------------------------------------------
def test_the_cli_imports_neither_dask_nor_taichi():
    code = ("import sys, rbcsph.cli; rbcsph.cli._parser(); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed', 'taichi')))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.stdout.strip() == "[]", done.stdout + done.stderr


def test_grid_product_zip_and_names(tmp_path):
    assert spec.split_values("1e4, [1,2] ,'a,b'") == ["1e4", "[1,2]", "'a,b'"]
    ra, n = spec.parse_vary("fluid.rayleigh=3e3,1e4"), spec.parse_vary("resolution.particles_per_height=16,24")
    grid = spec.Sweep(Path(QUICKSTART), ("run.max_steps=5",), (ra, n), False, tmp_path)
    members = grid.members()
    assert [m.name for m in members] == [f"fluid.rayleigh={a},resolution.particles_per_height={b}"
                                         for a in ("3e3", "1e4") for b in ("16", "24")]
    assert members[0].overrides == ("run.max_steps=5", "fluid.rayleigh=3e3", "resolution.particles_per_height=16")
    assert members[0].out == str(tmp_path / members[0].name)
    assert members[0].log == tmp_path / "logs" / f"{members[0].name}.log"  # the run folder holds only the run
    zipped = spec.Sweep(Path(QUICKSTART), (), (ra, n), True, tmp_path).members()
    assert [m.varied for m in zipped] == [(("fluid.rayleigh", "3e3"), ("resolution.particles_per_height", "16")),
                                          (("fluid.rayleigh", "1e4"), ("resolution.particles_per_height", "24"))]
    spec.validate(grid, members)


@pytest.mark.parametrize("vary, named", [
    (["--vary", "fluid.rayleig=1e4,3e4"], "unknown key 'fluid.rayleig'"),
    (["--vary", "fluid.rayleigh="], "--vary fluid.rayleigh: empty list of values"),
    (["--vary", "fluid.rayleigh=1e4,,3e4"], "an empty value"),
    (["--vary", "fluid.rayleigh=1e4,-3"], "override 'fluid.rayleigh=-3': fluid.rayleigh: must be > 0"),
    (["--vary", "cell.sides=periodic,walz"], "cell.sides=walz"),
    (["--vary", "fluid.rayleigh=1e4,1e4"], "a value is listed twice"),
    (["--vary", "fluid.rayleigh=1e4,3e4", "--vary", "fluid.prandtl=1", "--zip"], "--zip needs lists of one length"),
    (["--vary", "fluid.rayleigh=1e4", "--set", "fluid.rayleigh=3"], "also fixed by --set"),
    (["--set", "fluid.rayleigh=1e4"], "nothing to vary"),
])
def test_bad_sweep_is_exit_2_before_anything_starts(vary, named, tmp_path, capsys):
    out = tmp_path / "sweep"
    line = one_error_line(capsys, main(["sweep", QUICKSTART, "--out", str(out), *vary]))
    assert named in line, line
    assert not out.exists()


def test_sweep_file(tmp_path, capsys):
    (tmp_path / "ref.csv").write_text("rayleigh,spectral\n3000,1.660\n10000,2.652\n")
    (tmp_path / "grid.toml").write_text(f"""
[sweep]
case = {json.dumps(os.path.relpath(QUICKSTART, tmp_path))}
set = ["run.max_steps=5"]
reference = "ref.csv"
[sweep.vary]
"fluid.rayleigh" = [3e3, 1e4]
"cell.sides" = ["periodic"]
""")
    assert main(["sweep", str(tmp_path / "grid.toml"), "--out", str(tmp_path / "s"), "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines == [f"{tmp_path / 's'}/fluid.rayleigh=3000.0,cell.sides=periodic: run.max_steps=5 "
                     f"fluid.rayleigh=3000.0 cell.sides=\"periodic\"",
                     f"{tmp_path / 's'}/fluid.rayleigh=10000.0,cell.sides=periodic: run.max_steps=5 "
                     f"fluid.rayleigh=10000.0 cell.sides=\"periodic\""]
    (tmp_path / "bad.toml").write_text('[sweep]\ncase = "x.toml"\nworkrs = 2\n')
    assert "unknown key 'sweep.workrs'" in one_error_line(capsys, main(["sweep", str(tmp_path / "bad.toml")]))


def test_a_folder_is_reused_only_by_its_own_member(tmp_path):
    member = Member("a", QUICKSTART, ("run.max_steps=5",), str(tmp_path / "a"))
    assert plan(member, retry_failed=False) == "fresh"
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "notes.txt").write_text("mine")
    assert plan(member, retry_failed=False) == "conflict"  # not this member's run: left alone
    state = SweepState.open(tmp_path, {}, [member])
    state.save()
    other = Member("a", QUICKSTART, ("run.max_steps=6",), str(tmp_path / "a"))
    with pytest.raises(spec.SweepError, match="holds member a of another sweep"):
        SweepState.open(tmp_path, {}, [other])


def test_a_member_that_only_runs_longer_continues_its_folder(tmp_path):
    """A completed run whose member now asks for more steps (a run-length key) is extended
    from its checkpoint, not replaced; another physics key is another run."""
    from rbcsph.sweep.member import command, run_member

    out = str(tmp_path / "a")
    short = Member("a", QUICKSTART, (*TINY, "output.diagnostics_every=5", "run.max_steps=5"), out)
    assert run_member(short.as_dict(), {})["status"] == "completed"
    assert plan(short, retry_failed=False) == "skip"
    longer = Member("a", QUICKSTART, (*TINY, "output.diagnostics_every=5", "run.max_steps=10"), out)
    assert plan(longer, retry_failed=False) == "extend"
    assert command(longer, "extend", 1)[-2:] == ["--set", "run.max_steps=10"]
    row = run_member(longer.as_dict(), {})
    assert row["status"] == "completed" and row["action"] == "extend" and row["ended_by"] == "max_steps"
    assert _steps(Path(out)) == [0, 5, 10]  # continued: no row written twice, none lost
    assert plan(longer, retry_failed=False) == "skip"
    hotter = Member("a", QUICKSTART, (*TINY, "output.diagnostics_every=5", "run.max_steps=10", "plates.t_hot=306"),
                    out)  # fmt: skip
    assert plan(hotter, retry_failed=False) == "conflict"


# -- LocalCluster: a killed member, a stopped sweep, both resumed ----------------------------------
def _wait_for(condition, what, process, timeout=120):
    deadline = time.monotonic() + timeout
    while not condition():
        assert process.poll() is None, f"the sweep ended (exit {process.returncode}) before {what}"
        assert time.monotonic() < deadline, f"no {what} after {timeout} s"
        time.sleep(0.1)


def _steps(directory: Path) -> list[int]:
    try:
        return [int(r["step"]) for r in read_diagnostics_rows(directory / "diagnostics.csv")]
    except (OSError, ValueError):
        return []


def _member_process(directory: Path):
    import psutil

    for process in psutil.process_iter(["cmdline"]):
        cmdline = process.info["cmdline"] or []
        if "rbcsph.sweep.launch" in cmdline and str(directory) in cmdline:
            return process
    return None


def test_local_sweep_resumes_a_killed_member_and_a_stopped_sweep(tmp_path):
    out = tmp_path / "sweep"
    # The long member must still be running when it is killed and when the sweep is stopped:
    # 20,000 steps (a few seconds at 285 particles), t_end beyond them.
    command = sweep_command(out, "--vary", "run.max_steps=20,20000", "--set", "run.t_end=20", "--workers", "2")
    short, long = out / "run.max_steps=20", out / "run.max_steps=20000"
    log = open(tmp_path / "sweep.log", "w")

    # 1. The long member is SIGKILLed mid-run: the short one completes, the sweep says so (exit 1).
    sweep = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, cwd=tmp_path)
    _wait_for(lambda: (long / "checkpoint.npz").exists() and max(_steps(long), default=0) >= 200,
              "checkpoint of the long member", sweep)
    _member_process(long).kill()
    assert sweep.wait(timeout=120) == 1, (tmp_path / "sweep.log").read_text()
    state = json.loads((out / "sweep_state.json").read_text())["members"]
    assert state["run.max_steps=20"]["status"] == "completed"
    assert state["run.max_steps=20000"]["status"] == "interrupted"
    assert "SIGKILL" in state["run.max_steps=20000"]["reason"]
    kept = (short / "summary.json").stat().st_mtime_ns

    # 2. Re-run: the long member resumes; SIGTERM to the sweep stops it with a checkpoint (exit 143).
    killed_at = max(_steps(long))
    sweep = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, cwd=tmp_path)
    _wait_for(lambda: max(_steps(long), default=0) > killed_at + 100, "progress after the resume", sweep)
    sweep.send_signal(signal.SIGTERM)
    assert sweep.wait(timeout=120) == 143, (tmp_path / "sweep.log").read_text()
    summary = json.loads((long / "summary.json").read_text())
    assert summary["status"] == "interrupted" and (long / "checkpoint.npz").exists()
    assert json.loads((out / "sweep_state.json").read_text())["members"]["run.max_steps=20000"]["status"] == \
        "interrupted"

    # 3. Re-run to the end: the short member is kept, the long one completes without a repeated row.
    (tmp_path / "ref.csv").write_text("run.max_steps,made up\n20,1.0\n20000,1.5\n")
    done = subprocess.run([*command, "--reference", str(tmp_path / "ref.csv")], stdout=log, stderr=subprocess.STDOUT,
                          cwd=tmp_path, timeout=300)
    log.close()
    assert done.returncode == 0, (tmp_path / "sweep.log").read_text()
    assert (short / "summary.json").stat().st_mtime_ns == kept
    steps = _steps(long)
    assert steps == sorted(set(steps)) and steps[-1] == 20000
    attempts = (out / "logs" / "run.max_steps=20000.log").read_text()
    assert attempts.count("== rbcsph sweep: fresh") == 1 and attempts.count("== rbcsph sweep: resume") == 2
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    assert [(r["member"], r["status"], r["steps"]) for r in rows] == [("run.max_steps=20", "completed", 20),
                                                                     ("run.max_steps=20000", "completed", 20000)]
    assert all(r["nusselt_bottom"] > 0.9 and r["particles"] == 285 for r in rows)
    assert (out / "sweep.csv").read_text().count("\n") == 3 and (out / "sweep_nusselt.png").exists()


# -- a real scheduler and worker -----------------------------------------------------------------
@pytest.fixture
def dask_cluster(tmp_path):
    """``dask scheduler`` and one ``dask worker`` (two slots, cores=2), separate processes."""
    file = tmp_path / "scheduler.json"
    scheduler = subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--scheduler-file", str(file),
                                  "--host", "127.0.0.1", "--port", "0", "--no-dashboard"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path)
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(file.read_text())["address"]
        worker = subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--nworkers", "1", "--nthreads",
                                   "2", "--resources", "cores=2", "--no-dashboard", "--death-timeout", "60"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path)
        yield address
    finally:
        for process in (worker, scheduler):
            if process is not None:
                process.terminate()
        for process in (worker, scheduler):
            if process is not None:
                try:
                    process.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    process.kill()


def test_sweep_on_a_dask_scheduler_records_a_failed_member(dask_cluster, tmp_path):
    out = tmp_path / "sweep"
    # numerics.dt = 5e-3 s is 10x the acoustic limit: that member blows up at step 2
    done = subprocess.run(sweep_command(out, "--set", "run.max_steps=20", "--vary", "numerics.dt=4e-4,5e-3",
                                        "--scheduler", dask_cluster),
                          capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert done.returncode == 1, done.stderr
    assert f"scheduler {dask_cluster}: 1 worker(s), 2 slot(s), 1 'cores' resource(s) per member" in done.stderr
    rows = {r["member"]: r for r in json.loads((out / "sweep.json").read_text())["rows"]}
    good, bad = rows["numerics.dt=4e-4"], rows["numerics.dt=5e-3"]
    assert good["status"] == "completed" and good["steps"] == 20 and good["exit_code"] == 0
    assert bad["status"] == "failed" and bad["exit_code"] == 1 and "RunFailure" in bad["reason"]
    assert json.loads((out / "numerics.dt=5e-3" / "summary.json").read_text())["status"] == "failed"
    # a re-run keeps both as they are; --retry-failed would run the failed one again
    again = subprocess.run(sweep_command(out, "--set", "run.max_steps=20", "--vary", "numerics.dt=4e-4,5e-3",
                                         "--scheduler", dask_cluster),
                           capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert again.returncode == 1 and again.stderr.count("failed: RunFailure") == 1, again.stderr
    assert "completed before: kept" in again.stderr and "started" not in again.stderr
    retried = subprocess.run(sweep_command(out, "--set", "run.max_steps=20", "--vary", "numerics.dt=4e-4,5e-3",
                                           "--scheduler", dask_cluster, "--retry-failed"),
                             capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert retried.returncode == 1 and "numerics.dt=5e-3: starting afresh (folder emptied)" in retried.stderr
    assert (out / "logs" / "numerics.dt=5e-3.log").read_text().count("== rbcsph sweep: fresh") == 2
