"""What every validation study shares: running cases through the CLI, reading
their diagnostics, and writing a results JSON with the provenance of each number.

Each case runs as its own ``python -m rbcsph run`` process (exactly what a user
runs), single-threaded, ``--workers`` at a time, through the sweep engine
(rbcsph/sweep/engine.py: a Dask LocalCluster). A run whose folder already holds a
completed summary for the same command is not repeated, and an interrupted one resumes
from its checkpoint, so a study that was stopped picks up where it left off. A run's
console output is in ``logs/NAME.log`` beside its folder.
"""

from __future__ import annotations

import argparse
import dataclasses
import gzip
import json
import os
import platform
import shutil
import sys
import time
from pathlib import Path

import numpy as np


ROOT = Path(__file__).resolve().parent.parent
# This checkout's rbcsph (not an installed one) and validation.reference, the steady
# Boussinesq solver: before the first import of rbcsph.
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
from rbcsph.setup.lattice import default_smoothing_ratio  # noqa: E402
CASES = ROOT / "cases"
RESULTS = Path(__file__).resolve().parent / "results"
FIGURES = ROOT / "docs" / "figures"
RUNS = ROOT / "runs" / "validation"  # one folder per parameter set: see --runs
# Unfinished runs packed into the tree, to resume in another checkout (carry, restore)
CARRIED = Path(__file__).resolve().parent / "carried"
CARRIED_FILES = ("case.resolved.toml", "run.json", "checkpoint.npz")
# Every study runs rbcsph's 2-D defaults; the smoothing ratio is named in the run rows.
SMOOTHING_RATIO = default_smoothing_ratio(2)


@dataclasses.dataclass
class CaseRun:
    """One CLI run: a case file, its overrides and its output folder."""

    name: str
    case: Path
    overrides: dict
    out: Path

    def override_list(self) -> list[str]:
        """The overrides as the CLI's ``--set`` values (TOML literals)."""
        return [f"{key}={_toml_value(value)}" for key, value in self.overrides.items()]

    @property
    def summary_path(self) -> Path:
        return self.out / "summary.json"

    def summary(self) -> dict | None:
        try:
            return json.loads(self.summary_path.read_text())
        except (OSError, ValueError):
            return None

    def done(self) -> bool:
        marker = self.out / "validation_command.json"
        summary = self.summary()
        if summary is None or summary.get("status") != "completed" or not marker.exists():
            return False
        return json.loads(marker.read_text()) == {"case": str(self.case), "overrides": self.overrides}

    def diagnostics(self) -> dict[str, np.ndarray]:
        from rbcsph.output.files import read_diagnostics

        return read_diagnostics(self.out / "diagnostics.csv")


def _shown(path: Path) -> Path:
    """``path`` relative to the repository where it is inside it."""
    return path.relative_to(ROOT) if path.is_relative_to(ROOT) else path


def carried_folder(run: CaseRun) -> Path:
    return CARRIED / run.out.parent.name / run.name


def carry(run: CaseRun) -> Path | None:
    """Pack an unfinished run's resumable state (its resolved case, run description,
    checkpoint and gzipped diagnostics) into validation/carried/STUDY/RUN, so that a later
    checkout of the repository resumes it (:func:`restore`); None if there is nothing to carry."""
    if run.done() or not (run.out / "checkpoint.npz").is_file():
        return None
    folder = carried_folder(run)
    folder.mkdir(parents=True, exist_ok=True)
    for name in CARRIED_FILES:
        shutil.copy2(run.out / name, folder / name)
    with open(run.out / "diagnostics.csv", "rb") as source, gzip.open(folder / "diagnostics.csv.gz", "wb") as packed:
        shutil.copyfileobj(source, packed)
    return folder


def restore(run: CaseRun) -> bool:
    """Unpack a carried run into its (empty or missing) folder; the study then resumes it
    from its checkpoint, as any interrupted run (rbcsph/sweep/member.py: plan)."""
    folder = carried_folder(run)
    if not folder.is_dir() or (run.out.is_dir() and any(run.out.iterdir())):
        return False
    run.out.mkdir(parents=True, exist_ok=True)
    for name in CARRIED_FILES:
        shutil.copy2(folder / name, run.out / name)
    with gzip.open(folder / "diagnostics.csv.gz", "rb") as packed, open(run.out / "diagnostics.csv", "wb") as out:
        shutil.copyfileobj(packed, out)
    print(f"  {run.name}: restored from {_shown(folder)}", flush=True)
    return True


def drop_carried(run: CaseRun) -> None:
    """A run that completed no longer needs its carried state."""
    if run.done() and carried_folder(run).is_dir():
        shutil.rmtree(carried_folder(run))


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    return repr(value)


def _member(run: CaseRun, name: str):
    from rbcsph.sweep.member import Member

    return Member(name, str(run.case), tuple(run.override_list()), str(run.out))


def _finished(run: CaseRun, row: dict) -> dict:
    """A member's end as the studies report it: its summary, or a failure entry."""
    if row["status"] == "completed":
        marker = {"case": str(run.case), "overrides": run.overrides}
        (run.out / "validation_command.json").write_text(json.dumps(marker))
        print(f"  {run.name}: done in {row.get('process_seconds') or 0:.0f} s", flush=True)
        return run.summary()
    log = _member(run, run.name).log
    if row["status"] == "interrupted":  # stopped, not failed: the next start resumes it from its checkpoint
        error = f"{run.name}: stopped ({row.get('reason')}); the next start resumes it; see {log}"
        print(f"  STOPPED {error}", flush=True)
        return {"status": "interrupted", "error": error}
    error = f"{run.name}: rbcsph exited with {row.get('exit_code')} ({row.get('reason')}; see {log})"
    print(f"  FAILED {error}", flush=True)
    return {"status": "failed", "error": error}


def execute_all(runs: list[CaseRun], workers: int, threads: int = 1, pack: bool = False) -> dict[str, dict]:
    """Run the cases not done yet ``workers`` at a time (rbcsph/sweep/engine.py, one process
    each, as ``rbcsph sweep`` does); failures are reported, not fatal. SIGINT / SIGTERM stop
    the runs with a checkpoint and end the study (exit 130 / 143); the next start resumes them.
    ``pack`` (the studies' ``--carry``): run nothing; pack the unfinished runs into
    validation/carried/ (:func:`carry`) and end the study, or go on if all are done."""
    from rbcsph.sweep.engine import EngineOptions, run_members

    summaries, todo = {}, {}
    for run in runs:
        restore(run)
        if run.done():
            drop_carried(run)
            summaries[run.name] = run.summary()
        elif str(run.out) not in {str(r.out) for r in todo.values()}:  # a run listed twice runs once
            todo[f"{run.name}#{len(todo)}" if run.name in {r.name for r in todo.values()} else run.name] = run
    if pack and todo:
        for run in todo.values():
            folder = carry(run)
            print(f"  {run.name}: " + (f"carried in {_shown(folder)}" if folder else "nothing to carry"),
                  flush=True)  # fmt: skip
        raise SystemExit(0)
    # a folder holding another command's run is replaced, as a study always did (retry_failed, replace_other)
    options = EngineOptions(threads=threads, workers=workers, retry_failed=True, replace_other=True, cwd=str(ROOT))

    def finished(name, row):
        summaries[todo[name].name] = _finished(todo[name], row)
        drop_carried(todo[name])

    outcome = run_members([_member(run, name) for name, run in todo.items()], options, on_finish=finished)
    if outcome.signal is not None:
        print(f"  {outcome.signal.name}: the study stopped; its runs resume from their checkpoints", flush=True)
        raise SystemExit(outcome.exit_code)
    return summaries


def parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--workers", type=int, default=2, help="cases run at the same time")
    p.add_argument("--threads", type=int, default=1, help="threads of each case (a study's default: one)")
    p.add_argument("--quick", action="store_true", help="the reduced version the slow test runs")
    # resolved here: the CLI runs with the repository root as its working directory
    p.add_argument("--runs", type=lambda s: Path(s).resolve(), default=RUNS, help="where the case outputs go")
    p.add_argument("--results", type=lambda s: Path(s).resolve(), default=RESULTS, help="where the study JSON goes")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--carry", action="store_true",
                   help="run nothing: pack the unfinished runs into validation/carried/ (a later checkout resumes them)")
    return p


def provenance() -> dict:
    from rbcsph.run.summary import git_commit

    return {
        "git_commit": git_commit(),
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": f"{platform.node()} {platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}",
    }


def write_results(path: Path, data: dict, part: str | None = None) -> Path:
    """Write a study's results (with provenance) to ``path``, atomically.

    ``part`` names one piece of a study that is run piece by piece (one resolution, one
    start): the file keeps every part under "parts", each with its own provenance, and
    this call replaces only its own, so that a study has one result file.
    """
    from rbcsph.output.files import write_json

    path.parent.mkdir(parents=True, exist_ok=True)
    record = {**provenance(), **data}
    if part is not None:
        parts = json.loads(path.read_text()).get("parts", {}) if path.exists() else {}
        parts[part] = record
        record = {"study": data.get("study", path.stem), "parts": dict(sorted(parts.items()))}
    write_json(path, record)
    print(f"wrote {path}" + (f" (part {part})" if part else ""))
    return path


def fluid_of(case_path: Path, overrides: dict | None = None):
    """The FluidModel of a case after overrides (rbcsph.build.fluid), without building particles."""
    from rbcsph.config.case import load_case
    from rbcsph.build.fluid import build_fluid
    from rbcsph.config.runtime import current_settings, init_taichi

    if current_settings() is None:  # EOS set-up (the stiffened gas, the helium tables) runs kernels
        init_taichi("cpu", "f64", threads=1)
    case = load_case(case_path, [f"{k}={_toml_value(v)}" for k, v in (overrides or {}).items()])
    return build_fluid(case)


def free_fall_time(case_path: Path, overrides: dict) -> float:
    """t_ff of a case after overrides, without building particles."""
    return fluid_of(case_path, overrides).free_fall_time


def physical_overrides(overrides: dict) -> dict:
    """The overrides that change the physics (not run length, outputs or frames)."""
    return {k: v for k, v in overrides.items() if not k.startswith(("run.", "output.", "render."))}


def convection_run(name: str, case: Path, overrides: dict, duration_ff: float, root: Path,
                   outputs: int = 10, steady_window_ff: float | None = None) -> CaseRun:
    """A run of ``duration_ff`` free-fall times with a few outputs and no frames; with
    ``steady_window_ff``, one that ends once steady over that window (run.steady_window)."""
    t_ff = free_fall_time(case, physical_overrides(overrides))
    overrides = {**overrides, "run.t_end": duration_ff * t_ff, "output.interval": duration_ff * t_ff / outputs,
                 "render.every": 0}  # fmt: skip
    if steady_window_ff is not None:
        overrides["run.steady_window"] = steady_window_ff * t_ff
    return CaseRun(name, case, overrides, root / name)


NUSSELT = ("nusselt_bottom", "nusselt_top", "nusselt_volume")


def nusselt_statistics(run: CaseRun, window_ff: float, steady_tolerance: float = 0.01) -> dict:
    """Time averages of the three Nusselt estimators over the last ``window_ff`` t_ff.

    Steadiness: the window's first- and second-half means of each estimator
    differ by less than ``steady_tolerance`` (relative).
    """
    summary = run.summary() or {}
    row = {"run": run.name, "status": summary.get("status", "missing")}
    if row["status"] != "completed":
        return row
    series = run.diagnostics()
    t_ff = free_fall_time(run.case, physical_overrides(run.overrides))
    time_ff = series["time"] / t_ff
    end = time_ff[-1]
    window = time_ff >= end - window_ff
    half = time_ff >= end - 0.5 * window_ff
    steady = True
    for name in (*NUSSELT, "reynolds"):
        values = series[name][window]
        first, second = series[name][window & ~half].mean(), series[name][half].mean()
        row[name] = float(values.mean())
        row[f"{name}_std"] = float(values.std())
        row[f"{name}_half_change"] = float(second / first - 1.0)
        if name in NUSSELT:
            steady &= abs(second / first - 1.0) < steady_tolerance
    plates = 0.5 * (row["nusselt_bottom"] + row["nusselt_top"])
    row["nusselt_plates"] = plates
    row["estimator_spread"] = float(max(row[n] for n in NUSSELT) / min(row[n] for n in NUSSELT) - 1.0)
    row["steady"] = bool(steady)
    row["window_free_fall_times"] = [float(end - window_ff), float(end)]
    # git_commit: the checkout when the run wrote its summary (a done run is reused when a study is
    # re-run after the code changed, and its row should say from when it is)
    for key in ("fluid_particles", "particles", "steps", "wall_seconds", "wall_seconds_split", "mach_max", "escaped_max", "git_commit"):
        row[key] = summary.get(key)
    row["particles_per_height"] = run.overrides.get("resolution.particles_per_height")
    row["smoothing_ratio"] = summary.get("case_resolved", {}).get("resolution", {}).get(
        "smoothing_ratio", run.overrides.get("resolution.smoothing_ratio", SMOOTHING_RATIO))  # the run's own h/dr
    return row


def reference_rows(runs: list[CaseRun], rayleighs, references, window_ff: float) -> list[dict]:
    """nusselt_statistics of each run with its Ra and reference Nu attached."""
    rows = []
    for run, rayleigh, reference in zip(runs, rayleighs, references, strict=True):
        row = nusselt_statistics(run, window_ff)
        row.update(rayleigh=rayleigh, reference=reference)
        rows.append(row)
    return rows


def nusselt_table(rows) -> str:
    """Markdown table of nusselt_statistics rows that carry "rayleigh" and "reference"."""
    lines = ["| Ra | L/dr | h/dr | Nu bottom | Nu top | Nu volume | reference | plates error | estimator spread | steady | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        if r["status"] != "completed":
            lines.append(f"| {r['run']} | | | {r['status']} | | | | | | | |")
            continue
        ref = r["reference"]
        error = f"{100 * (r['nusselt_plates'] / ref - 1):+.1f} %" if ref else ""
        lines.append(f"| {r['rayleigh']:g} | {r['particles_per_height']} | {r['smoothing_ratio']:g} | {r['nusselt_bottom']:.3f} | "
                     f"{r['nusselt_top']:.3f} | {r['nusselt_volume']:.3f} | {ref or ''} | {error} | "
                     f"{100 * r['estimator_spread']:.1f} % | {'yes' if r['steady'] else 'no'} | {r['wall_seconds']:.0f} |")  # fmt: skip
    return "\n".join(lines)


def final_state_figure(run: CaseRun, path: Path, field: str = "temperature", size=(1280, 720)) -> None:
    """The run's last particle frame rendered off-screen (rbcsph.output.render, as ``rbcsph render``)."""
    from rbcsph.output.render import render_frame
    from rbcsph.output.vtu import read_frames
    from rbcsph.run.description import RunDescription

    frame, d = read_frames(run.out)[-1], RunDescription.read(run.out)
    data = frame.load()
    speed = float(np.max(data["speed"], initial=0.0)) if field == "velocity" else None
    path.parent.mkdir(parents=True, exist_ok=True)
    render_frame(data, field, d.t_cold, d.t_hot, frame.time, d.rayleigh, d.dim, d.height, d.widths, speed, size, path,
                 periodic=d.periodic)  # fmt: skip
    print(f"wrote {path}")


def nusselt_series_figure(case_runs: list[CaseRun], path: Path, title: str, reference: dict | None = None) -> None:
    """Nu(t) of every run (plates mean solid, volume dotted), one colour per run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.4))
    for k, run in enumerate(case_runs):
        if (run.summary() or {}).get("status") != "completed":
            continue
        s = run.diagnostics()
        t = s["time"] / free_fall_time(run.case, physical_overrides(run.overrides))
        colour = f"C{k % 10}"
        ax.plot(t, 0.5 * (s["nusselt_bottom"] + s["nusselt_top"]), color=colour, lw=1.2, label=run.name)
        ax.plot(t, s["nusselt_volume"], color=colour, lw=0.8, ls=":")
        if reference and run.name in reference:
            ax.axhline(reference[run.name], color=colour, lw=0.8, ls="--")
    ax.set_xlabel(r"$t / t_{ff}$")
    ax.set_ylabel("Nu (plates: solid, volume: dotted, reference: dashed)")
    ax.set_title(title)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    print(f"wrote {path}")
