"""Throughput of the full rbcsph step (not a test).

One step = kick-drift, cell-list rebuild with reordering, density summation and
EOS, the fused rates pass (pressure force, viscosity, conduction) and kick, on
a jittered lattice in a periodic box (hexagonal in 2-D, bcc in 3-D, h = 2.2 dr in 2-D and 2.0 dr in 3-D,
rbcsph's default smoothing ratio, isobaric linear-law fluid). Prints particle-steps per second and writes JSON.

    python benchmarks/throughput.py                 # the standard set, f64 and f32
    python benchmarks/throughput.py --quick         # a seconds-long smoke run
    python benchmarks/throughput.py --threads 1 --precision f64 --sizes 2d:80000

Each (precision) runs in its own process because Taichi's precision is fixed
at initialisation. Timings are the best of several chunks: the machine is shared.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

DEFAULT_SIZES = ("2d:10000", "2d:40000", "2d:160000", "3d:30000")
RESULTS = Path(__file__).with_name("results")


def parse_size(text: str) -> tuple[int, int]:
    dim, count = text.lower().split(":")
    return int(dim.rstrip("d")), int(float(count))


def lattice_cells(dim: int, count: int) -> tuple[int, ...]:
    """Lattice cells for about ``count`` particles in a box of aspect 2 (2-D) or 2:1:1 (3-D)."""
    if dim == 2:  # hexagonal: two particles per cell, cell aspect sqrt(3)
        rows = max(4, round(math.sqrt(count / 2 / (2 * math.sqrt(3)))))
        return (max(6, round(count / 2 / rows)), rows)
    side = max(4, round((count / 2 / 2) ** (1 / 3)))
    return (2 * side, side, side)


#: Pair terms of the benchmark step. "bare": pressure force, viscosity and conduction
#: (the issue's step); "defaults": also the anti-clumping terms that rbcsph's case files
#: switch on by default (artificial pressure 0.2, Lennard-Jones core r0 = 0.5 dr between all pairs).
PROFILES = ("bare", "defaults")


#: Modules of the package layout and their names in the flat layout of earlier revisions.
FLAT_LAYOUT = {"fluids.eos": "eos", "fluids.transport": "transport", "setup.boxes": "boxes", "setup.lattice": "geometry",
               "physics.options": "physics", "sph.integrator": "integrator", "config.schema": "case",
               "build.simulation": "simulation"}  # fmt: skip


def package_module(package: str, name: str):
    """A module of ``package`` by its path in the package layout, or in the flat one of
    earlier revisions (ab_step.py compares across the two)."""
    import importlib

    try:
        return importlib.import_module(f"{package}.{name}")
    except ModuleNotFoundError:
        return importlib.import_module(f"{package}.{FLAT_LAYOUT[name]}")


def build_solver(dim: int, count: int, smoothing_ratio: float | None = None, profile: str = "bare",
                 package: str = "rbcsph"):  # fmt: skip
    """The benchmark box (Taichi already initialised); ``smoothing_ratio`` None: rbcsph's default h/dr.
    ``package``: the name rbcsph is imported under (ab_step.py loads two versions side by side)."""
    import numpy as np

    def module(name):
        return package_module(package, name)

    eos = module("fluids.eos")
    return module("setup.boxes").periodic_box(
        eos.IsobaricEOS(
            eos.LinearLaw(density=1.0, expansion=0.02, heat_capacity=1.0, reference_temperature=1.0),
            pressure=1.0,
            sound_speed=1.0,
        ),
        module("fluids.transport").ConstantTransport(0.01, 0.01),
        lattice_cells(dim, count),
        spacing=1.0,
        smoothing_ratio=module("setup.lattice").default_smoothing_ratio(dim) if smoothing_ratio is None else smoothing_ratio,
        temperature=lambda x: 1.0 + 0.05 * np.sin(2 * np.pi * x[:, 0] / x[:, 0].max()),
        velocity=lambda x: 0.01 * np.random.default_rng(1).standard_normal(x.shape),
        jitter_fraction=0.2,
        seed=1,
        physics=physics_options(package, dim, background_pressure=0.05, **profile_options(profile, package)),
        time_step=fixed_time_step(package, 0.05),
    )


def physics_options(package: str, dim: int, **values):
    """PhysicsOptions: the bare SPH terms plus ``values`` (the flat layout had defaults instead of ``bare``)."""
    options = package_module(package, "physics.options").PhysicsOptions
    return options.bare(dim, **values) if hasattr(options, "bare") else options(gravity=(0.0,) * dim, **values)


def fixed_time_step(package: str, dt: float):
    """TimeStepLimits with a fixed dt [s] (the factors: the case schema's defaults)."""
    n = package_module(package, "config.schema").Numerics()
    return package_module(package, "sph.integrator").TimeStepLimits(cfl=n.cfl, viscous=n.viscous_number,
                                                                    heat=n.heat_number, force=n.force_number,
                                                                    fixed_dt=dt)  # fmt: skip


def profile_options(profile: str, package: str = "rbcsph") -> dict:
    """PhysicsOptions of a PROFILES entry (spacing 1 m, c = 1 m/s)."""
    if profile == "bare":
        return {}
    if profile == "defaults":  # the case files' numerics defaults, as rbcsph.build maps them
        Numerics = package_module(package, "config.schema").Numerics
        LENNARD_JONES_STRENGTH_OVER_C2 = package_module(package, "build.simulation").LENNARD_JONES_STRENGTH_OVER_C2

        n = Numerics()
        return {"particle_spacing": 1.0, "artificial_pressure": n.artificial_pressure,
                "artificial_pressure_exponent": n.artificial_pressure_exponent,
                "lennard_jones_strength": LENNARD_JONES_STRENGTH_OVER_C2 * 1.0**2,
                "lennard_jones_radius": n.lennard_jones_range, "lennard_jones_fluid": n.lennard_jones_pairs == "all"}  # fmt: skip
    raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")


def measure(dim: int, count: int, steps: int, chunks: int, smoothing_ratio: float | None = None,
            profile: str = "bare") -> dict:
    """Time the full step in this process (Taichi already initialised)."""
    import taichi as ti

    start = time.perf_counter()
    solver = build_solver(dim, count, smoothing_ratio, profile)
    solver.step()
    ti.sync()
    first_step = time.perf_counter() - start
    n = solver.particles.count
    timings = []
    for _ in range(chunks):
        ti.sync()
        t0 = time.perf_counter()
        solver.run(steps=steps)
        ti.sync()
        timings.append(time.perf_counter() - t0)
    best = min(timings)
    from rbcsph.sph.inspection import CellListProbe

    neighbours = CellListProbe(solver.cells).neighbour_counts(solver.particles) - 1  # without self
    return {
        "dim": dim,
        "profile": profile,
        "smoothing_ratio": solver.settings.smoothing_length,  # h / dr: the lattice spacing is 1 m
        "particles": n,
        "steps_per_chunk": steps,
        "chunks": chunks,
        "seconds_per_step": best / steps,
        "particle_steps_per_second": n * steps / best,
        "median_particle_steps_per_second": n * steps / sorted(timings)[len(timings) // 2],
        "neighbours_per_particle": float(neighbours.mean()),
        "setup_and_first_step_seconds": first_step,
    }


def worker(args) -> None:
    from rbcsph.config.runtime import init_taichi

    init_taichi(args.arch, args.precision, threads=args.threads if args.arch == "cpu" else None)
    results = [measure(*parse_size(size), args.steps, args.chunks, args.smoothing_ratio, args.profile) for size in args.sizes]
    print(json.dumps(results))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", nargs="+", default=list(DEFAULT_SIZES), help="e.g. 2d:40000 3d:30000")
    parser.add_argument("--precision", nargs="+", default=["f64", "f32"], choices=["f64", "f32"])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--arch", default="cpu", choices=["cpu", "cuda", "vulkan"],
                        help="Taichi arch (on a GPU the thread count is ignored)")
    parser.add_argument("--steps", type=int, default=20, help="steps per timed chunk")
    parser.add_argument("--chunks", type=int, default=5, help="timed chunks (best is reported)")
    parser.add_argument("--rounds", type=int, default=2, help="interleaved repetitions (A B A B)")
    parser.add_argument("--smoothing-ratio", type=float, help="h/dr (default: rbcsph's, 2.2 in 2-D and 2.0 in 3-D)")
    parser.add_argument("--profile", default="bare", choices=PROFILES, help="pair terms (see PROFILES)")
    parser.add_argument("--quick", action="store_true", help="tiny sizes, one thread, f64: a smoke run")
    parser.add_argument("--output", type=Path, default=RESULTS / "throughput.json")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        args.precision, args.threads = args.precision[0], args.threads[0]
        worker(args)
        return 0
    if args.quick:
        args.sizes, args.precision, args.threads = ["2d:2000"], ["f64"], [1]
        args.steps, args.chunks, args.rounds = 5, 2, 1
    best: dict[tuple, dict] = {}
    # Interleave configurations (A B A B) so that load from other jobs hits all of them.
    for round_index in range(args.rounds):
        for precision in args.precision:
            for threads in args.threads:
                command = [sys.executable, __file__, "--worker", "--arch", args.arch, "--precision", precision,
                           "--threads", str(threads),
                           "--steps", str(args.steps), "--chunks", str(args.chunks), "--profile", args.profile,
                           *(["--smoothing-ratio", str(args.smoothing_ratio)] if args.smoothing_ratio else []),
                           "--sizes", *args.sizes]  # fmt: skip
                output = subprocess.run(command, check=True, capture_output=True, text=True).stdout
                for result in json.loads(output.strip().splitlines()[-1]):
                    result.update(precision=precision, threads=threads, round=round_index, arch=args.arch)
                    key = (result["dim"], result["particles"], precision, threads)
                    if key not in best or result["particle_steps_per_second"] > best[key]["particle_steps_per_second"]:
                        best[key] = result
                    print(
                        f"round {round_index}: {result['dim']}-D N={result['particles']:>7d} {precision} "
                        f"threads={threads}: {result['particle_steps_per_second'] / 1e6:6.3f} M particle-steps/s "
                        f"({result['seconds_per_step'] * 1e3:7.2f} ms/step, "
                        f"{result['neighbours_per_particle']:.1f} neighbours, "
                        f"first step {result['setup_and_first_step_seconds']:.1f} s)",
                        flush=True,
                    )
    runs = list(best.values())
    report = {
        "benchmark": "full rbcsph step, periodic box, jittered lattice, h/dr "
        + (f"{args.smoothing_ratio:g}" if args.smoothing_ratio else "default (2.2 in 2-D, 2.0 in 3-D)")
        + f", pair terms '{args.profile}'",
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count()},
        "load_average": os.getloadavg(),
        "runs": runs,
    }
    try:
        import taichi

        report["taichi"] = taichi.__version__
    except Exception:  # noqa: BLE001 - informational only
        pass
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(report, indent=2))
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
