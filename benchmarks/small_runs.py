"""Small runs, two versions in one process: the fixed cost of a step (not a test).

The quick-start cell (periodic, Ra 1e4, L/dr 24, plates, diagnostics every 20 steps)
widened to about 1k, 1.6k (the quick start itself), 3k, 10k and 30k particles, run
through ``Simulation.run`` as a case runs, so that the time per step includes the
diagnostics rows and the Python between steps, not only the kernels. As in
ab_step.py, each git revision's ``rbcsph/`` is unpacked under its own package name
and both versions alternate in short samples (A B A B) on one Taichi runtime. The
fixed cost per step is the intercept of a straight-line fit of the median step time
against the particle count (docs/performance.md, "Small runs"). Prints particle-steps
per second and writes JSON.

    python benchmarks/small_runs.py HEAD~1 WORKTREE [--threads 1 2] [--samples 8]
    python benchmarks/small_runs.py fdcf10f HEAD --aspect-ratios 2.0 --recheck NAME

``--recheck NAME`` keeps the file's main report and stores this one under ``rechecks.NAME``
(the same benchmark re-run on another day or for one size: one result file).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from ab_step import NAMES, add_pair_arguments, paired_workers, write_report

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).with_name("results")
CASE = ROOT / "cases" / "quickstart.toml"
#: Aspect ratios of the quick-start cell (L/dr 24): 1 080, 1 620, 3 240, 9 720 and 30 780 particles.
ASPECT_RATIOS = (4 / 3, 2.0, 4.0, 12.0, 38.0)


def worker(args) -> None:
    import importlib

    import taichi as ti

    sys.path.insert(0, args.packages)
    modules = [{part: importlib.import_module(f"{name}.{part}") for part in ("config.runtime", "config.case",
                                                                               "build.simulation")}
               for name in NAMES]  # fmt: skip
    settings = modules[0]["config.runtime"].init_taichi("cpu", "f64", threads=args.threads)
    modules[1]["config.runtime"]._current = settings  # one runtime for both (see ab_step.py)
    runs = []
    for aspect_ratio in args.aspect_ratios:
        simulations = []
        for m in modules:
            case = m["config.case"].load_case(CASE, [f"cell.aspect_ratio={aspect_ratio!r}", "render.every=0"])
            simulations.append(m["build.simulation"].build_simulation(case, write=False))
        for sim in simulations:
            advance(sim, 20)  # compiled and warm
        seconds = [[], []]
        for _ in range(args.samples):
            for sim, times in zip(simulations, seconds):
                start = time.perf_counter()
                advance(sim, args.steps)
                ti.sync()
                times.append((time.perf_counter() - start) / args.steps)
        a, b = (np.array(t) for t in seconds)
        count = simulations[0].solver.particles.count
        runs.append({"aspect_ratio": aspect_ratio, "particles": count,
                     "ms_per_step_a": float(np.median(a)) * 1e3, "ms_per_step_b": float(np.median(b)) * 1e3,
                     "ratio_b_over_a": float(np.median(b / a)),
                     "million_particle_steps_per_second_a": count / float(np.median(a)) / 1e6,
                     "million_particle_steps_per_second_b": count / float(np.median(b)) / 1e6})  # fmt: skip
    print(json.dumps({"threads": args.threads, "runs": runs}))


def advance(sim, steps: int) -> None:
    """``steps`` more steps of ``sim`` as its run loop takes them (with the scheduled
    diagnostics rows and checks), without the once-per-run summary."""
    target = sim.solver.step_count + steps
    sim.control = dataclasses.replace(sim.control, max_steps=target, t_end=1e30)
    while sim.solver.step_count < target:
        if hasattr(sim, "advance_to_next_action"):
            sim.advance_to_next_action()
        else:  # the loop of revisions before it
            sim.solver.step()
            sim.schedules.after_step(sim)


def intercept(runs, key: str) -> tuple[float, float]:
    """(fixed ms per step, ns per particle-step) of a least-squares line through the runs."""
    n = np.array([r["particles"] for r in runs], dtype=float)
    t = np.array([r[key] for r in runs])
    slope, fixed = np.polyfit(n, t, 1)
    return float(fixed), float(slope * 1e6)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_pair_arguments(parser)
    parser.add_argument("--aspect-ratios", type=float, nargs="+", default=list(ASPECT_RATIOS))
    parser.add_argument("--samples", type=int, default=8, help="A B pairs per size")
    parser.add_argument("--steps", type=int, default=200, help="steps per sample")
    parser.add_argument("--output", type=Path, default=RESULTS / "small_runs.json")
    parser.add_argument("--recheck", metavar="NAME", help="store the report under rechecks.NAME of --output")
    args = parser.parse_args(argv)
    if args.worker:
        args.threads = args.threads[0]
        worker(args)
        return 0
    report = {"revision_a": args.revision_a, "revision_b": args.revision_b, "case": "cases/quickstart.toml",
              "samples": args.samples, "steps_per_sample": args.steps, "results": []}  # fmt: skip
    arguments = ["--samples", str(args.samples), "--steps", str(args.steps), "--aspect-ratios",
                 *map(str, args.aspect_ratios)]  # fmt: skip
    for threads, run in paired_workers(__file__, args, arguments):
        for version in ("a", "b"):
            fixed, per_particle = intercept(run["runs"], f"ms_per_step_{version}")
            run[f"fixed_ms_per_step_{version}"], run[f"ns_per_particle_step_{version}"] = fixed, per_particle
        report["results"].append(run)
        for r in run["runs"]:
            print(f"threads={threads} N={r['particles']:6d}: A {r['ms_per_step_a']:7.3f} ms "
                  f"({r['million_particle_steps_per_second_a']:.2f} M/s), B {r['ms_per_step_b']:7.3f} ms "
                  f"({r['million_particle_steps_per_second_b']:.2f} M/s), B/A {r['ratio_b_over_a']:.3f}",
                  flush=True)  # fmt: skip
        print(f"threads={threads}: fixed cost per step A {run['fixed_ms_per_step_a']:.3f} ms, "
              f"B {run['fixed_ms_per_step_b']:.3f} ms; per particle-step A {run['ns_per_particle_step_a']:.0f} "
              f"ns, B {run['ns_per_particle_step_b']:.0f} ns", flush=True)  # fmt: skip
    if args.recheck:
        from ab_step import commit_of

        for key in ("revision_a", "revision_b"):
            report[key.replace("revision", "commit")] = commit_of(report[key])
        main_report = json.loads(args.output.read_text()) if args.output.exists() else {}
        main_report.setdefault("rechecks", {})[args.recheck] = report
        args.output.write_text(json.dumps(main_report, indent=1) + "\n")  # its own commits stay as written
        print(f"wrote {args.output} (rechecks.{args.recheck})")
        return 0
    return write_report(args.output, report)


if __name__ == "__main__":
    sys.exit(main())
