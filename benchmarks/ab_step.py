"""Two versions of rbcsph timed in one process, step for step (not a test).

On a shared machine the speed of the same code varies by 1.5x within minutes
(docs/performance.md, "Machine and method"), which hides changes of a few per cent between
runs in separate processes, even interleaved. Here both versions live in one
process: each git revision's ``rbcsph/`` is unpacked under its own package name
(``rbcsph_a``, ``rbcsph_b``, imports rewritten), both build the benchmark box of
throughput.py on one Taichi runtime, and short samples alternate A B A B, so
that both see the same machine. The result is the distribution of the paired
ratios B/A of the time per step (below 1: B is faster), and a check that both
versions computed the same density.

    python benchmarks/ab_step.py HEAD~1 HEAD [--threads 1 2] [--particles 80000]
    python benchmarks/ab_step.py 0626c4a WORKTREE     # WORKTREE: the files as they are now
    python benchmarks/ab_step.py 0626c4a HEAD --dim 3 --particles 256000 --smoothing-ratio 1.7 --threads 1 --steps 1

Each thread count runs in its own process (Taichi's thread count is fixed at
initialisation). Writes JSON (default benchmarks/results/ab_step.json).
"""

from __future__ import annotations

import argparse
import io
import json
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).with_name("results")
NAMES = ("rbcsph_a", "rbcsph_b")
ABSOLUTE_IMPORT = re.compile(r"^(\s*)(from|import) rbcsph\b", re.MULTILINE)


def unpack(revision: str, name: str, folder: Path) -> None:
    """rbcsph/ of ``revision`` (WORKTREE: the working tree) as package ``name`` in ``folder``."""
    target = folder / name
    if revision == "WORKTREE":
        shutil.copytree(ROOT / "rbcsph", target, ignore=shutil.ignore_patterns("__pycache__"))
    else:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", revision, "rbcsph"], check=True,
                                 capture_output=True).stdout  # fmt: skip
        with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
            extra = {"filter": "data"} if hasattr(tarfile, "data_filter") else {}  # Python >= 3.11.4, 3.10.12
            tar.extractall(folder / "unpacked", **extra)
        shutil.move(folder / "unpacked" / "rbcsph", target)
    for path in target.rglob("*.py"):  # absolute imports (and lazy ones by name) would load the installed rbcsph
        text = ABSOLUTE_IMPORT.sub(lambda m: f"{m.group(1)}{m.group(2)} {name}", path.read_text())
        path.write_text(text.replace('"rbcsph.', f'"{name}.'))


def add_pair_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments every A/B benchmark takes: the two revisions, the thread counts and
    the worker's hidden flags."""
    parser.add_argument("revision_a", help="git revision (or WORKTREE)")
    parser.add_argument("revision_b", help="git revision (or WORKTREE)")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--packages", help=argparse.SUPPRESS)


def paired_workers(script, args, arguments):
    """Both revisions unpacked, then ``script --worker`` once per thread count (Taichi's
    thread count is fixed per process): yields (threads, the worker's last JSON line)."""
    with tempfile.TemporaryDirectory() as folder:
        for name, revision in zip(NAMES, (args.revision_a, args.revision_b)):
            unpack(revision, name, Path(folder))
        for threads in args.threads:
            command = [sys.executable, str(script), args.revision_a, args.revision_b, "--worker", "--packages", folder,
                       "--threads", str(threads), *arguments]  # fmt: skip
            result = subprocess.run(command, capture_output=True, text=True)
            if result.returncode != 0:
                print(result.stderr[-3000:], file=sys.stderr)
                raise SystemExit(1)
            yield threads, json.loads(result.stdout.strip().splitlines()[-1])


def commit_of(revision: str) -> str:
    """The commit a revision name stands for (WORKTREE: HEAD's, with the working tree's changes)."""
    name = "HEAD" if revision == "WORKTREE" else revision
    found = subprocess.run(["git", "-C", str(ROOT), "rev-parse", name], capture_output=True, text=True)
    commit = found.stdout.strip() or "unknown"
    return f"{commit} + working tree" if revision == "WORKTREE" else commit


def write_report(path: Path, report: dict) -> int:
    """The benchmark's JSON, written, with the commits its revision names stood for; the exit status 0."""
    for key in ("revision_a", "revision_b"):
        if key in report:
            report[key.replace("revision", "commit")] = commit_of(report[key])
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=1) + "\n")
    print(f"wrote {path}")
    return 0


def worker(args) -> None:
    import importlib

    import numpy as np
    import taichi as ti

    sys.path.insert(0, args.packages)
    sys.path.insert(0, str(Path(__file__).parent))
    from throughput import build_solver

    def runtime(name):  # the package layout, or the flat one of earlier revisions
        try:
            return importlib.import_module(f"{name}.config.runtime")
        except ModuleNotFoundError:
            return importlib.import_module(f"{name}.runtime")

    runtimes = [runtime(name) for name in NAMES]
    settings = runtimes[0].init_taichi("cpu", args.precision, threads=args.threads)
    # One Taichi runtime for both versions: B's init_taichi would reset it (and A's fields). The
    # revisions compared are old ones too, so this sets the module state every version has,
    # rather than a public call that only newer versions would know.
    runtimes[1]._current = settings
    solvers = [build_solver(args.dim, args.particles, args.smoothing_ratio, args.profile, package=name) for name in NAMES]
    for solver in solvers:
        solver.run(steps=3)  # compiled and warm
    seconds = [[], []]
    for _ in range(args.samples):
        for solver, times in zip(solvers, seconds):
            ti.sync()
            start = time.perf_counter()
            solver.run(steps=args.steps)
            ti.sync()
            times.append((time.perf_counter() - start) / args.steps)
    a, b = (np.array(t) for t in seconds)
    ratio = b / a
    # In creation order: two versions with different cell grids sort the particles differently.
    density = [s.particles.get("density")[np.argsort(s.particles.get("identity"))] for s in solvers]
    quantiles = (10, 25, 50, 75, 90)
    print(json.dumps({
        "threads": args.threads,
        "particles": solvers[0].particles.count,
        "samples": args.samples,
        "steps_per_sample": args.steps,
        "ms_per_step_a": {f"p{q}": float(np.percentile(a, q)) * 1e3 for q in (0,) + quantiles},
        "ms_per_step_b": {f"p{q}": float(np.percentile(b, q)) * 1e3 for q in (0,) + quantiles},
        "ratio_b_over_a": {f"p{q}": float(np.percentile(ratio, q)) for q in quantiles},
        "max_density_difference": float(np.abs(density[0] - density[1]).max() / np.abs(density[0]).max()),
    }))  # fmt: skip


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_pair_arguments(parser)
    parser.add_argument("--dim", type=int, default=2, choices=[2, 3])
    parser.add_argument("--particles", type=int, default=80000)
    parser.add_argument("--smoothing-ratio", type=float, default=1.5)
    parser.add_argument("--profile", default="bare", choices=["bare", "defaults"])
    parser.add_argument("--precision", default="f64", choices=["f64", "f32"])
    parser.add_argument("--samples", type=int, default=60, help="A B pairs")
    parser.add_argument("--steps", type=int, default=2, help="steps per sample")
    parser.add_argument("--output", type=Path, default=RESULTS / "ab_step.json")
    args = parser.parse_args(argv)
    if args.worker:
        args.threads = args.threads[0]
        worker(args)
        return 0
    report = {"revision_a": args.revision_a, "revision_b": args.revision_b, "dim": args.dim,
              "smoothing_ratio": args.smoothing_ratio,
              "profile": args.profile, "precision": args.precision, "runs": []}  # fmt: skip
    arguments = ["--dim", str(args.dim), "--particles", str(args.particles), "--smoothing-ratio", str(args.smoothing_ratio),
                 "--profile", args.profile, "--precision", args.precision, "--samples", str(args.samples),
                 "--steps", str(args.steps)]  # fmt: skip
    for threads, run in paired_workers(__file__, args, arguments):
        report["runs"].append(run)
        r = run["ratio_b_over_a"]
        print(f"threads={threads} {args.dim}-D N={run['particles']}: step time B/A median {r['p50']:.3f} "
              f"(quartiles {r['p25']:.3f}-{r['p75']:.3f}) over {run['samples']} pairs; "
              f"A {run['ms_per_step_a']['p50']:.2f} ms, B {run['ms_per_step_b']['p50']:.2f} ms median; "
              f"density differs by {run['max_density_difference']:.1e}", flush=True)  # fmt: skip
    return write_report(args.output, report)


if __name__ == "__main__":
    sys.exit(main())
