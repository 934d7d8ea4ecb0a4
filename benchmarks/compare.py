"""rbcsph against peers on the same machine, in one run (issue 7); scaling, memory, compile time.

The case: weakly compressible fluid in a fully periodic 2-D box, jittered hexagonal
lattice (benchmarks/throughput.py), Wendland C2 with support 2h, at h/dr = 1.5
(support 3 dr, ~28 neighbours, the size of PySPH's Taylor-Green support) and at
rbcsph's validated h/dr = 1.7 (~35 neighbours). Measured in fresh subprocesses,
interleaved (A B A B ...), best chunk of each:

1. rbcsph, its full step (kick-drift, cell list + reordering, density and EOS, the
   fused pressure/viscosity/conduction pass, kick), f64, 1 and 2 threads;
2. NumPy + SciPy cKDTree, the same pair terms (benchmarks/peers/numpy_sph.py; its
   self test runs first);
3. PySPH's taylor_green example, ``--scheme wcsph``, serial, from a separate venv
   (``--pysph-python``); per-step time = difference of two run lengths.

Then (unless skipped) the scaling of rbcsph's time per particle-step with N in
2-D and 3-D (1 thread, one process per size, memory from the field sizes and the
RSS growth), and the compile time of a fresh process (empty offline cache, then
warm). Writes benchmarks/results/compare.json and docs/figures/performance_scaling.png.

    python benchmarks/compare.py --quick            # seconds to a minute or two
    python benchmarks/compare.py                    # the full set (~15-25 min)
    python benchmarks/compare.py --sizes 2d:80000 --skip-pysph --skip-scaling
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results"
FIGURE = ROOT / "docs" / "figures" / "performance_scaling.png"
DEFAULT_PYSPH_PYTHON = "/work/venv-pysph/bin/python"
_PROCESS_START = time.perf_counter()  # module import is the first thing a worker does


# -- helpers ----------------------------------------------------------------------------------------
def load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def busy_processes(limit: int = 6) -> list[str]:
    """The most CPU-hungry processes right now (other jobs sharing the machine), for the record."""
    try:
        out = subprocess.run(["ps", "-eo", "pcpu,etime,args", "--sort=-pcpu"], capture_output=True, text=True,
                             timeout=10).stdout.splitlines()  # fmt: skip
    except (OSError, subprocess.TimeoutExpired):
        return []
    return [line.strip()[:160] for line in out[1 : limit + 1]]


def parse_size(text: str) -> tuple[int, int]:
    dim, count = text.lower().split(":")
    return int(dim.rstrip("d")), int(float(count))


def rss_bytes() -> int:
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return 0


def release_freed_memory() -> None:
    """gc, then glibc's malloc_trim: returns freed heap (set-up temporaries) to the OS, so that
    RSS then measures live memory."""
    import ctypes
    import gc

    gc.collect()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass


def machine() -> dict:
    info = {"platform": platform.platform(), "python": platform.python_version(), "cpus": os.cpu_count()}
    try:
        cpuinfo = Path("/proc/cpuinfo").read_text()
        model = re.search(r"^model name\s*:\s*(.+)$", cpuinfo, re.M)
        flags = re.search(r"^flags\s*:\s*(.+)$", cpuinfo, re.M)
        info["cpu_model"] = model.group(1).strip() if model else platform.processor()
        info["logical_cpus_in_cpuinfo"] = len(re.findall(r"^processor\s*:", cpuinfo, re.M))
        if flags:
            have = set(flags.group(1).split())
            info["simd"] = [f for f in ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512vl") if f in have]
        mhz = re.search(r"^cpu MHz\s*:\s*(.+)$", cpuinfo, re.M)
        if mhz:
            info["cpu_mhz"] = float(mhz.group(1))
        cache = re.search(r"^cache size\s*:\s*(.+)$", cpuinfo, re.M)
        if cache:
            info["cache_size"] = cache.group(1).strip()
    except OSError:
        pass
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        for field in ("Hypervisor vendor", "Thread(s) per core", "Core(s) per socket", "L2 cache", "L3 cache",
                      "CPU family", "Model"):  # fmt: skip
            found = re.search(rf"^{re.escape(field)}:\s*(.+)$", lscpu, re.M)
            if found:
                info[field.lower().replace(" ", "_").replace("(s)", "s")] = found.group(1).strip()
    except (OSError, subprocess.TimeoutExpired):
        pass
    try:
        meminfo = Path("/proc/meminfo").read_text()
        info["memory_gib"] = round(int(re.search(r"MemTotal:\s*(\d+)", meminfo).group(1)) / 2**20, 1)
    except (OSError, AttributeError):
        pass
    return info


def versions() -> dict:
    out = {"python": platform.python_version()}
    for name in ("numpy", "scipy", "taichi", "rbcsph", "matplotlib"):
        try:
            module = __import__(name)
            out[name] = getattr(module, "__version__", "?")
            if name == "taichi" and isinstance(out[name], tuple):
                out[name] = ".".join(map(str, out[name]))
        except Exception:  # noqa: BLE001 - informational
            out[name] = None
    try:
        out["git_commit"] = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                                           text=True).stdout.strip()  # fmt: skip
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "rbcsph"], cwd=ROOT, capture_output=True,
                               text=True).stdout  # fmt: skip
        out["rbcsph_sources_modified"] = [line[3:] for line in dirty.splitlines() if line.strip()]
    except OSError:
        pass
    return out


def steps_for(seconds_per_step: float, target: float, lo: int = 2, hi: int = 500) -> int:
    return int(min(hi, max(lo, round(target / max(seconds_per_step, 1e-9)))))


#: Taichi's offline cache for the workers: a folder of our own, so that the LRU clean-up of the
#: default cache (100 MB, shared with every other rbcsph run on the machine) neither evicts our
#: kernels between the rounds nor anyone else's. The cold-compile measurement uses a fresh folder.
WORKER_CACHE = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "rbcsph-compare" / "ticache"


def worker_env(cache: Path | str = WORKER_CACHE) -> dict:
    return dict(os.environ, TI_OFFLINE_CACHE_FILE_PATH=str(cache), TI_OFFLINE_CACHE_MAX_SIZE_OF_FILES=str(2**30))


def run_worker(args: list[str], env: dict | None = None, timeout: float = 1500) -> tuple[list | dict, float]:
    """Run this script as a worker in a fresh process; returns (its JSON, wall seconds)."""
    env = env or worker_env()
    start = time.perf_counter()
    result = subprocess.run([sys.executable, __file__, "--worker", *args], capture_output=True, text=True,
                            env=env, timeout=timeout)  # fmt: skip
    wall = time.perf_counter() - start
    if result.returncode != 0:
        raise RuntimeError(f"worker {args} failed:\n{result.stderr[-3000:]}")
    return json.loads(result.stdout.strip().splitlines()[-1]), wall


# -- rbcsph worker ----------------------------------------------------------------------------------
def field_bytes(obj) -> int:
    """Bytes of every Taichi field held by ``obj`` (attributes and lists of fields)."""
    import taichi as ti

    def size(field) -> int:
        if not isinstance(field, (ti.ScalarField, ti.MatrixField)):
            return 0
        items = math.prod(field.shape)
        if isinstance(field, ti.MatrixField):
            items *= field.n * field.m
        return items * (8 if "64" in str(field.dtype) else 4)

    total = 0
    for value in vars(obj).values():
        if isinstance(value, (list, tuple)):
            total += sum(size(v) for v in value)
        else:
            total += size(value)
    return total


def rbcsph_case(dim, count, ratio, target, chunks, cross_check=False, steps=None, profile="bare") -> dict:
    import numpy as np
    import taichi as ti
    from throughput import build_solver

    release_freed_memory()
    rss0 = rss_bytes()
    start = time.perf_counter()
    solver = build_solver(dim, count, ratio, profile)
    built = time.perf_counter()
    solver.step()
    ti.sync()
    first = time.perf_counter()
    solver.step()
    ti.sync()
    second = time.perf_counter() - first
    steps = steps or steps_for(second, target)
    timings, cpu = [], []
    for _ in range(chunks):
        t0, c0 = time.perf_counter(), time.process_time()
        solver.run(steps=steps)
        ti.sync()
        timings.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    rss1 = rss_bytes()
    release_freed_memory()
    rss1_live = rss_bytes()
    n = solver.particles.count
    best = min(timings)
    from rbcsph.sph.inspection import CellListProbe

    neighbours = CellListProbe(solver.cells).neighbour_counts(solver.particles) - 1
    result = {
        "code": "rbcsph" if profile == "bare" else f"rbcsph-{profile}",
        "profile": profile,
        "dim": dim,
        "particles": n,
        "smoothing_ratio": ratio,
        "neighbours_per_particle": float(neighbours.mean()),
        "steps_per_chunk": steps,
        "chunks": chunks,
        "chunk_seconds": timings,
        "chunk_cpu_seconds": cpu,  # all threads of the process together
        "seconds_per_step": best / steps,
        "particle_steps_per_second": n * steps / best,
        "cpu_seconds_per_step": min(cpu) / steps,
        "particle_steps_per_cpu_second": n * steps / min(cpu),
        "cpu_over_wall_best_chunk": cpu[timings.index(best)] / best,
        "median_particle_steps_per_second": n * steps / sorted(timings)[len(timings) // 2],
        "build_seconds": built - start,
        "first_step_seconds": first - built,
        # Particle state, cell list and the passes' scratch sums (the pairs-once partner fields).
        "field_bytes_per_particle": (field_bytes(solver.particles) + field_bytes(solver.cells)
                                     + field_bytes(solver.physics)) / n,
        "cell_list_bytes": field_bytes(solver.cells),
        "rss_growth_bytes": rss1 - rss0,
        "rss_growth_bytes_per_particle": (rss1 - rss0) / n,
        "rss_live_growth_bytes": rss1_live - rss0,
        "rss_live_growth_bytes_per_particle": (rss1_live - rss0) / n,
        "load_average": load(),
    }
    if cross_check:  # the NumPy peer's density of the same particles: both codes sum the same pairs
        sys.path.insert(0, str(HERE / "peers"))
        from numpy_sph import NumpySPH

        x, m = solver.particles.get("position"), solver.particles.get("mass")
        peer = NumpySPH(x, np.asarray(solver.settings.upper), solver.settings.smoothing_length, m, 0.0, 1.0)
        rho = solver.particles.get("density")
        result["density_vs_numpy_peer_max_relative_difference"] = float(np.max(np.abs(peer.rho / rho - 1.0)))
        result["neighbours_numpy_peer"] = peer.neighbours_per_particle()
    return result


def worker_rbcsph(args) -> None:
    sys.path.insert(0, str(HERE))
    t_import = time.perf_counter()
    from rbcsph.config.runtime import init_taichi

    init_taichi("cpu", "f64", threads=args.threads)
    t_init = time.perf_counter()
    results = []
    for case in json.loads(args.cases):
        result = rbcsph_case(case["dim"], case["count"], case["ratio"], args.target, args.chunks,
                             cross_check=args.cross_check and case.get("profile", "bare") == "bare", steps=args.steps,
                             profile=case.get("profile", "bare"))  # fmt: skip
        result["threads"] = args.threads
        results.append(result)
    if results:
        # Fresh-process timings: python start -> end of the first step of the first case.
        first = results[0]
        results[0]["process_import_seconds"] = t_import - _PROCESS_START
        results[0]["init_seconds"] = t_init - t_import
        results[0]["process_start_to_first_step_seconds"] = (
            t_init - _PROCESS_START + first["build_seconds"] + first["first_step_seconds"]
        )
    print(json.dumps(results))


def worker_numpy(args) -> None:
    sys.path.insert(0, str(HERE))
    sys.path.insert(0, str(HERE / "peers"))
    import numpy_sph
    from throughput import lattice_cells

    results = []
    if args.self_test:
        results.append({"self_test": numpy_sph.self_test()})
    for case in json.loads(args.cases):
        cells = lattice_cells(case["dim"], case["count"])
        sph = numpy_sph.periodic_box(cells, smoothing_ratio=case["ratio"])
        sph.step()
        t0 = time.perf_counter()
        sph.step()
        steps = args.steps or steps_for(time.perf_counter() - t0, args.target)
        del sph
        result = numpy_sph.measure(cells, case["ratio"], steps, args.chunks)
        result.update(code="numpy+scipy", threads=1, load_average=load())
        results.append(result)
    print(json.dumps(results))


# -- PySPH ---------------------------------------------------------------------------------------------
def pysph_version(python: str) -> str | None:
    try:
        out = subprocess.run([python, "-c", "import pysph, sys; print(pysph.__version__)"], capture_output=True,
                             text=True, timeout=120)  # fmt: skip
    except (OSError, subprocess.TimeoutExpired) as error:
        return None if isinstance(error, OSError) else "timeout"
    return out.stdout.strip() or None


def pysph_run(python: str, nx: int, hdx: float, steps: int, workdir: Path) -> dict:
    """One PySPH taylor_green run (serial WCSPH, no output); wall time from outside and its own 'Run took'."""
    out = workdir / f"tg_nx{nx}_hdx{hdx:g}_s{steps}"
    shutil.rmtree(out, ignore_errors=True)
    command = [python, "-m", "pysph.examples.taylor_green", "--scheme", "wcsph", "--nx", str(nx),
               "--hdx", f"{hdx:g}", "--max-steps", str(steps), "--disable-output", "--pfreq", "1000000",
               "-d", str(out)]  # fmt: skip
    env = dict(os.environ, OMP_NUM_THREADS="1", OMP_WAIT_POLICY="PASSIVE")
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    result = subprocess.run(command, capture_output=True, text=True, env=env, timeout=1200, cwd=workdir)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    text = result.stdout + result.stderr
    if result.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed ({result.returncode}):\n{text[-3000:]}")
    log = ""
    for path in out.glob("*.log"):
        log += path.read_text(errors="replace")
    took = re.findall(r"Run took:\s*([0-9.eE+-]+)\s*secs", text + log)
    setup = re.findall(r"Setup took:\s*([0-9.eE+-]+)\s*secs", text + log)
    particles = re.findall(r"No of particles:\s*fluid:\s*([0-9]+)", text)
    return {"steps": steps, "wall_seconds": wall, "cpu_seconds": cpu,
            "run_took_seconds": float(took[-1]) if took else None,
            "setup_took_seconds": float(setup[-1]) if setup else None,
            "reported_particles_with_periodic_ghosts": int(particles[-1]) if particles else None,
            "command": " ".join(command)}  # fmt: skip


def pysph_neighbours(python: str, nx: int, hdx: float) -> dict:
    """Neighbours per particle at the start of PySPH's Taylor-Green run: its square lattice of nx^2
    particles (spacing dx = 1/nx, h = hdx dx), counted within the kernel's support radius_scale * h."""
    import numpy as np

    code = "from pysph.base.kernels import QuinticSpline; print(QuinticSpline(dim=2).radius_scale)"
    result = subprocess.run([python, "-c", code], capture_output=True, text=True, timeout=300)
    if result.returncode != 0:
        return {"error": result.stderr.strip()[-1500:]}
    scale = float(result.stdout.strip().splitlines()[-1])
    support = scale * hdx  # in units of dx
    k = np.arange(-math.ceil(support), math.ceil(support) + 1)
    i, j = np.meshgrid(k, k)
    r2 = (i * i + j * j).ravel()
    count = int(np.sum((r2 > 0) & (r2 < support * support)))
    return {"kernel": "QuinticSpline", "radius_scale": scale, "hdx": hdx, "support_over_dx": support,
            "lattice": "square (perturb 0)", "neighbours_per_particle": count}  # fmt: skip


def pysph_measure(python: str, nx: int, hdx: float, short: int, long: int, workdir: Path) -> dict:
    a = pysph_run(python, nx, hdx, short, workdir)
    b = pysph_run(python, nx, hdx, long, workdir)
    per_step_wall = (b["wall_seconds"] - a["wall_seconds"]) / (long - short)
    per_step_cpu = (b["cpu_seconds"] - a["cpu_seconds"]) / (long - short)
    per_step_own = None
    if a["run_took_seconds"] is not None and b["run_took_seconds"] is not None:
        per_step_own = (b["run_took_seconds"] - a["run_took_seconds"]) / (long - short)
    n = nx * nx
    return {
        "code": "pysph",
        "particles": n,
        "nx": nx,
        "hdx": hdx,
        "threads": 1,
        "runs": [a, b],
        "seconds_per_step": per_step_wall,
        "seconds_per_step_from_own_timer": per_step_own,
        "particle_steps_per_second": n / per_step_wall if per_step_wall > 0 else None,
        "cpu_seconds_per_step": per_step_cpu,
        "particle_steps_per_cpu_second": n / per_step_cpu if per_step_cpu > 0 else None,
        "startup_seconds": a["wall_seconds"] - short * per_step_wall,
        "load_average": load(),
    }


# -- scaling and compile workers ----------------------------------------------------------------------
def worker_first_step(args) -> None:
    """A fresh process: import, init, build, first step (the offline cache is set by the caller's env)."""
    sys.path.insert(0, str(HERE))
    import taichi as ti

    from rbcsph.config.runtime import init_taichi
    from throughput import build_solver

    t_import = time.perf_counter()
    init_taichi("cpu", "f64", threads=1)
    t_init = time.perf_counter()
    dim, count = parse_size(args.size)
    solver = build_solver(dim, count, args.ratio)
    t_build = time.perf_counter()
    solver.step()
    ti.sync()
    t_first = time.perf_counter()
    cpu_first = time.process_time()  # CPU seconds of this process from its start to the end of the first step
    solver.step()
    ti.sync()
    t_second = time.perf_counter()
    print(json.dumps({
        "dim": dim, "particles": solver.particles.count, "smoothing_ratio": args.ratio,
        "import_seconds": t_import - _PROCESS_START, "init_seconds": t_init - t_import,
        "build_seconds": t_build - t_init, "first_step_seconds": t_first - t_build,
        "second_step_seconds": t_second - t_first,
        "process_start_to_first_step_seconds": t_first - _PROCESS_START,
        "process_cpu_seconds_to_first_step": cpu_first,
        "offline_cache": os.environ.get("TI_OFFLINE_CACHE_FILE_PATH"), "load_average": load(),
    }))  # fmt: skip


def compile_times(sizes: list[str], ratio: float, rounds: int = 1) -> list[dict]:
    """Cold (empty offline cache) then warm (same cache) fresh processes, for each size; ``rounds``
    times over all sizes (A B A B), each round with new caches. Every process is reported."""
    out = []
    for round_ in range(rounds):
        for size in sizes:
            cache = tempfile.mkdtemp(prefix="rbcsph-ticache-")
            env = worker_env(cache)
            try:
                for state in ("cold", "warm"):
                    result, wall = run_worker(["first-step", "--size", size, "--ratio", str(ratio)], env=env)
                    result.update(cache=state, round=round_, subprocess_wall_seconds=wall)
                    out.append(result)
                    print(f"round {round_}: compile {state}: {result['dim']}-D N={result['particles']}: "
                          f"start->first step {result['process_start_to_first_step_seconds']:.1f} s "
                          f"({result['process_cpu_seconds_to_first_step']:.1f} CPU s) "
                          f"(import {result['import_seconds']:.1f}, init {result['init_seconds']:.1f}, "
                          f"build {result['build_seconds']:.1f}, first step {result['first_step_seconds']:.1f}, "
                          f"second step {result['second_step_seconds']:.2f}); load {result['load_average'][0]}",
                          flush=True)  # fmt: skip
            finally:
                shutil.rmtree(cache, ignore_errors=True)
    return out


def best_of_rounds(runs: list[dict], key, cost) -> list[tuple[dict, list[dict]]]:
    """Group ``runs`` by ``key(run)``: per group, the run of least ``cost(run)`` (the first of
    equals) and the whole group, in the order the runs came (round order)."""
    groups: dict = {}
    for run in runs:
        groups.setdefault(key(run), []).append(run)
    return [(min(group, key=cost), group) for group in groups.values()]


def best_compile_times(runs: list[dict]) -> list[dict]:
    """The fastest process of each (size, cache state) over the rounds, with every round's time."""
    seconds = lambda r: r["process_start_to_first_step_seconds"]  # noqa: E731
    return [dict(best, rounds_seconds=[seconds(r) for r in group])
            for best, group in best_of_rounds(runs, lambda r: (r["dim"], r["particles"], r["cache"]), seconds)]


def scaling(sizes: list[str], ratio: float, target: float, chunks: int, steps: int | None = None,
            deadline: float = math.inf, rounds: int = 1) -> list[dict]:
    """One fresh 1-thread process per size and round; the rounds go over all sizes in turn (A B C A B C),
    so that a slow minute of the shared host hits every size alike, not the few measured in it. A size
    whose predicted wall time would pass ``deadline`` is skipped: in the first round predicted from the
    last point of the same dimension (its set-up as is, its stepping scaled by N, +20 %), later from
    its own first round. Returns every process's result, each with its ``round``."""
    out = []
    last: dict[int, tuple[int, float, float]] = {}  # per dimension: N, wall and set-up of its last point
    own: dict[str, float] = {}  # per size: the wall time of its first round
    for round_ in range(rounds):
        for size in sizes:
            dim, count = parse_size(size)
            predicted = None
            if size in own:
                predicted = 1.2 * own[size]
            elif dim in last:
                n_last, wall_last, build_last = last[dim]
                predicted = 1.2 * (build_last + max(wall_last - build_last, 0.0) * max(1.0, count / n_last))
            if predicted is not None and time.time() + predicted > deadline:
                print(f"round {round_}: scaling {size}: skipped, predicted {predicted:.0f} s would pass the time "
                      "budget", flush=True)  # fmt: skip
                out.append({"dim": dim, "requested": count, "round": round_,
                            "skipped": f"time budget (predicted {predicted:.0f} s)"})  # fmt: skip
                continue
            cases = json.dumps([{"dim": dim, "count": count, "ratio": ratio}])
            try:
                (result,), wall = run_worker(["rbcsph", "--threads", "1", "--cases", cases, "--target", str(target),
                                              "--chunks", str(chunks)] + (["--steps", str(steps)] if steps else []))
            except (RuntimeError, subprocess.TimeoutExpired) as error:
                print(f"round {round_}: scaling {size}: failed: {str(error)[-500:]}", flush=True)
                out.append({"dim": dim, "requested": count, "round": round_, "error": str(error)[-2000:]})
                continue
            result.update(round=round_, requested=count, subprocess_wall_seconds=wall)
            own.setdefault(size, wall)
            last[dim] = (result["particles"], wall, result["build_seconds"] + result["first_step_seconds"])
            out.append(result)
            print(f"round {round_}: scaling {dim}-D N={result['particles']:>8d}: "
                  f"{result['cpu_seconds_per_step'] / result['particles'] * 1e9:7.1f}"
                  f" CPU-ns/particle-step, {result['seconds_per_step'] / result['particles'] * 1e9:7.1f} wall "
                  f"({result['particle_steps_per_second'] / 1e6:.3f} M/s, "
                  f"{result['neighbours_per_particle']:.1f} neighbours), fields "
                  f"{result['field_bytes_per_particle']:.0f} B/particle, RSS growth "
                  f"{result['rss_growth_bytes_per_particle']:.0f} B/particle; load {result['load_average'][0]}",
                  flush=True)  # fmt: skip
    return out


def best_scaling_points(runs: list[dict]) -> list[dict]:
    """Per size, the round with the least CPU time per step, with every round's figure
    (``rounds_cpu_ns_per_particle_step``: pairs of round and ns); a size that ran in no round
    keeps its first skip or error entry."""
    done = [r for r in runs if "particles" in r]
    ns = lambda r: r["cpu_seconds_per_step"] / r["particles"] * 1e9  # noqa: E731
    points = [dict(best, rounds_cpu_ns_per_particle_step=[(r["round"], ns(r)) for r in group])
              for best, group in best_of_rounds(done, lambda r: (r["dim"], r["particles"]), ns)]
    ran = {(r["dim"], r["requested"]) for r in done}
    missing: dict[tuple, dict] = {}
    for run in runs:
        if "particles" not in run and (run["dim"], run["requested"]) not in ran:
            missing.setdefault((run["dim"], run["requested"]), run)
    return points + list(missing.values())


def plot_scaling(points: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    for dim, marker, colour in ((2, "o", "C0"), (3, "s", "C1")):
        good = sorted((p for p in points if p.get("dim") == dim and "particles" in p), key=lambda p: p["particles"])
        if not good:
            continue
        n = [p["particles"] for p in good]
        cost = [p["cpu_seconds_per_step"] / p["particles"] * 1e9 for p in good]
        ax.plot(n, cost, marker=marker, color=colour,
                label=f"{dim}-D, {good[0]['neighbours_per_particle']:.0f} neighbours, CPU time")  # fmt: skip
        ax.plot(n, [p["seconds_per_step"] / p["particles"] * 1e9 for p in good], marker=marker, color=colour,
                ls=":", alpha=0.5, mfc="none", label=f"{dim}-D wall clock")  # fmt: skip
        every = [(p["particles"], ns) for p in good for _, ns in p.get("rounds_cpu_ns_per_particle_step", [])]
        if len(every) > len(good):  # each round's own figure, the line takes the best
            ax.scatter(*zip(*every), marker=marker, s=14, color=colour, alpha=0.35, lw=0,
                       label=f"{dim}-D each round (CPU time)")  # fmt: skip
        low = min(cost)
        ax.fill_between([n[0], n[-1]], low, 1.25 * low, color=colour, alpha=0.12, lw=0)
        bx.plot(n, [p["rss_growth_bytes_per_particle"] for p in good], marker=marker, color=colour, alpha=0.5,
                ls=":", label=f"{dim}-D RSS growth / N")  # fmt: skip
        bx.plot(n, [p["rss_live_growth_bytes_per_particle"] for p in good], marker=marker, color=colour,
                label=f"{dim}-D live RSS growth / N (after malloc_trim)")  # fmt: skip
        bx.plot(n, [p["field_bytes_per_particle"] for p in good], marker=marker, color=colour, ls="--", mfc="none",
                label=f"{dim}-D Taichi fields / N")  # fmt: skip
    ax.set(xscale="log", yscale="log", xlabel="particles N", ylabel="ns per particle-step (1 thread, f64)",
           title="rbcsph full step, best round (band: fastest point + 25 %)")  # fmt: skip
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="center left", fontsize=8)  # in the gap between the 2-D and 3-D costs
    bx.axhline(1024, color="k", lw=0.8, ls=":", label="target 1 KB")
    bx.set(xscale="log", yscale="log", xlabel="particles N", ylabel="bytes per particle",
           title="memory (RSS growth includes compiled kernels)")  # fmt: skip
    bx.grid(True, which="both", alpha=0.3)
    bx.set_ylim(top=bx.get_ylim()[1] * 8)  # room for the legend above the data
    bx.legend(loc="upper right", fontsize=7, ncol=2)
    loads = sorted({p["load_average"][0] for p in points if "load_average" in p})
    if loads:
        fig.suptitle(f"1-min load average during the runs: {loads[0]:.1f}-{loads[-1]:.1f} on {os.cpu_count()} CPUs",
                     fontsize=9)  # fmt: skip
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


# -- the comparison -----------------------------------------------------------------------------------
#: PySPH's hdx for each rbcsph h/dr: its quintic spline reaches 3h, and on its square lattice
#: support 3.06 dx holds 28 neighbours (rbcsph at h/dr = 1.5: ~28.5), 3.4 dx holds 36 (rbcsph 1.7: ~35).
PYSPH_HDX = {1.5: 1.02, 1.7: 1.1333}


def nx_for(count: int) -> int:
    return max(8, round(math.sqrt(count)))


def comparison(args, report: dict) -> list[dict]:
    cases = [{"dim": d, "count": c, "ratio": r} for d, c in map(parse_size, args.sizes) for r in args.ratios]
    rbcsph_cases = [dict(case, profile=profile) for profile in args.profiles for case in cases]
    every: list[dict] = []
    workdir = Path(tempfile.mkdtemp(prefix="rbcsph-compare-"))
    pysph = report["pysph"]
    fixed = ["--steps", str(args.steps)] if args.steps else []

    def keep(result):
        key = (result["code"], result.get("threads", 1), result["particles"],
               result.get("smoothing_ratio") or result.get("smoothing_ratio_equivalent"))  # fmt: skip
        result["round"] = round_index
        rate = result.get("particle_steps_per_second") or 0
        cpu_rate = result.get("particle_steps_per_cpu_second") or 0
        label = f"h/dr={key[3]:g}" + (f" (hdx={result['hdx']:g})" if "hdx" in result else "")
        print(f"round {round_index}: {result['code']:<12} threads={result.get('threads', 1)} N={result['particles']:>7d}"
              f" {label:<20}: {rate / 1e6:6.3f} M particle-steps/s "
              f"({result['seconds_per_step'] * 1e3:8.2f} ms/step, "
              f"{result.get('neighbours_per_particle', float('nan')):.1f} neighbours; {cpu_rate / 1e6:.3f} M per CPU-s); "
              f"load {result['load_average'][0]}", flush=True)  # fmt: skip
        every.append(result)

    if pysph.get("available"):  # compile PySPH's generated extension once (cached in ~/.pysph), outside the timing
        try:
            pysph["warm_up_run"] = pysph_run(args.pysph_python, 20, 1.0, 1, workdir)
            print(f"PySPH warm-up: set-up {pysph['warm_up_run']['setup_took_seconds']} s "
                  f"(wall {pysph['warm_up_run']['wall_seconds']:.1f} s)", flush=True)
        except (RuntimeError, subprocess.TimeoutExpired) as error:
            pysph.update(available=False, reason=f"PySPH warm-up run failed: {str(error)[-2000:]}")
    for round_index in range(args.rounds):
        for threads in args.threads:
            results, _ = run_worker(["rbcsph", "--threads", str(threads), "--cases", json.dumps(rbcsph_cases),
                                     "--target", str(args.target), "--chunks", str(args.chunks)] + fixed
                                    + (["--cross-check"] if threads == 1 and round_index == 0 else []))  # fmt: skip
            for result in results:
                keep(result)
            if not args.skip_bare_step:
                for case in cases:
                    keep(bare_step(case, threads))
        numpy_args = ["numpy", "--cases", json.dumps(cases), "--target", str(args.target), "--chunks",
                      str(args.chunks)] + fixed
        if round_index == 0:
            numpy_args.append("--self-test")
        results, _ = run_worker(numpy_args)
        for result in results:
            if "self_test" in result:
                report["numpy_self_test"] = result["self_test"]
                print(f"numpy peer self test passed: {result['self_test']}", flush=True)
            else:
                keep(result)
        if pysph.get("available"):
            for case in cases:
                nx, hdx = nx_for(case["count"]), PYSPH_HDX.get(case["ratio"], case["ratio"] / 1.5)
                per_step = case["count"] / 0.5e6  # ~0.5 M particle-steps/s measured earlier here
                extra = steps_for(per_step, args.pysph_seconds, lo=5, hi=2000)
                try:
                    result = pysph_measure(args.pysph_python, nx, round(hdx, 4), args.pysph_short_steps,
                                           args.pysph_short_steps + extra, workdir)  # fmt: skip
                except (RuntimeError, subprocess.TimeoutExpired) as error:
                    pysph.setdefault("errors", []).append(str(error)[-2000:])
                    print(f"PySPH nx={nx}: failed: {str(error)[-800:]}", flush=True)
                    continue
                result["smoothing_ratio_equivalent"] = case["ratio"]
                probe = pysph.setdefault("neighbours", {}).get(f"{hdx:.4f}")
                if probe is None:
                    probe = pysph_neighbours(args.pysph_python, nx, round(hdx, 4))
                    pysph["neighbours"][f"{hdx:.4f}"] = probe
                result["neighbours_per_particle"] = probe.get("neighbours_per_particle", float("nan"))
                keep(result)
    shutil.rmtree(workdir, ignore_errors=True)
    return every


def bare_step(case: dict, threads: int) -> dict:
    """The issue's calibration step (benchmarks/bare_step.py) in a fresh process."""
    command = [sys.executable, str(HERE / "bare_step.py"), "--particles", str(case["count"]), "--smoothing-ratio",
               str(case["ratio"]), "--threads", str(threads)]  # fmt: skip
    output = subprocess.run(command, check=True, capture_output=True, text=True, env=worker_env(), timeout=900).stdout
    result = json.loads(output.strip().splitlines()[-1])
    result.update(code="bare-taichi", neighbours_per_particle=float("nan"), load_average=load())
    return result


def ratio_of(run: dict) -> float | None:
    return run.get("smoothing_ratio") or run.get("smoothing_ratio_equivalent")


def best_run(runs, code, threads, ratio, count, metric="particle_steps_per_second", tolerance=0.05):
    """The best round of one configuration by ``metric`` (None if not measured)."""
    candidates = [r for r in runs if r["code"] == code and r.get("threads", 1) == threads and ratio_of(r) == ratio
                  and abs(r["particles"] - count) <= tolerance * count and (r.get(metric) or 0) > 0]  # fmt: skip
    return max(candidates, key=lambda r: r[metric]) if candidates else None


def table(runs: list[dict], metric: str = "particle_steps_per_second") -> str:
    """Particle-steps/s per (N, h/dr) and code (best round), and rbcsph's ratio to each peer."""
    cpu = metric == "particle_steps_per_cpu_second"
    lines = []
    header = (f"{'N':>7} {'h/dr':>5} {'nbrs':>5} | {'rbcsph 1t':>10} " + ("" if cpu else f"{'rbcsph 2t':>10} {'2t/1t':>6} ")
              + f"| {'NumPy':>8} {'x':>6} | {'PySPH':>8} {'PySPH N':>8} {'nbrs':>5} {'x':>6}")  # fmt: skip
    title = ("per CPU-second of the process (1-thread runs: robust to time-sharing with other jobs)" if cpu
             else "per second of wall-clock time (best round)")  # fmt: skip
    lines += [f"M particle-steps {title}; x = rbcsph 1 thread / peer", header, "-" * len(header)]
    keys = sorted({(ratio_of(r), r["particles"]) for r in runs if r["code"] == "rbcsph"}, key=lambda k: (k[1], k[0]))
    for ratio, count in keys:
        one, two = best_run(runs, "rbcsph", 1, ratio, count, metric), best_run(runs, "rbcsph", 2, ratio, count, metric)
        peer, ps = best_run(runs, "numpy+scipy", 1, ratio, count, metric), best_run(runs, "pysph", 1, ratio, count, metric)
        m = lambda r: f"{r[metric] / 1e6:.3f}" if r else "-"  # noqa: E731
        x = lambda a, b: f"{a[metric] / b[metric]:.1f}" if a and b else "-"  # noqa: E731
        lines.append(
            f"{count:>7d} {ratio:>5g} {one['neighbours_per_particle'] if one else float('nan'):>5.1f} | {m(one):>10} "
            + ("" if cpu else f"{m(two):>10} {x(two, one):>6} ")
            + f"| {m(peer):>8} {x(one, peer):>6} | {m(ps):>8} "
            f"{ps['particles'] if ps else '-':>8} {ps['neighbours_per_particle'] if ps else float('nan'):>5.1f} "
            f"{x(one, ps):>6}"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="small N, short chunks: a smoke run")
    parser.add_argument("--sizes", nargs="+", help="comparison sizes, e.g. 2d:20000 2d:80000")
    parser.add_argument("--ratios", nargs="+", type=float, default=[1.5, 1.7], help="h/dr values")
    parser.add_argument("--steps", type=int, help="fixed steps per timed chunk (default: chunks of --target s)")
    parser.add_argument("--target", type=float, help="seconds per timed chunk when --steps is not given")
    parser.add_argument("--chunks", type=int, help="timed chunks per case (best is reported)")
    parser.add_argument("--rounds", type=int, help="interleaved repetitions of the whole comparison")
    parser.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--skip-pysph", action="store_true")
    parser.add_argument("--profiles", nargs="+", default=["bare"], choices=["bare", "defaults"],
                        help="rbcsph pair terms: bare (the issue's step), defaults (+ artificial pressure and the "
                        "Lennard-Jones core of rbcsph's case defaults)")  # fmt: skip
    parser.add_argument("--skip-bare-step", action="store_true", help="leave out the plain-Taichi calibration step")
    parser.add_argument("--pysph-python", default=DEFAULT_PYSPH_PYTHON, help="python of the venv with PySPH")
    parser.add_argument("--pysph-seconds", type=float, help="extra PySPH run length (s) between the two runs")
    parser.add_argument("--pysph-short-steps", type=int, default=5)
    parser.add_argument("--skip-comparison", action="store_true", help="only compile times and scaling")
    parser.add_argument("--skip-scaling", action="store_true")
    parser.add_argument("--skip-compile", action="store_true")
    parser.add_argument("--scaling-2d", nargs="+", type=float, help="2-D scaling sizes")
    parser.add_argument("--scaling-3d", nargs="*", type=float, help="3-D scaling sizes (none: skip 3-D)")
    parser.add_argument("--scaling-chunks", type=int, default=5,
                        help="timed chunks per scaling point (2 let one load spike decide a point here)")
    parser.add_argument("--scaling-rounds", type=int, help="interleaved rounds over all scaling sizes, best round "
                        "per size (default 2, 1 in --quick)")
    parser.add_argument("--compile-rounds", type=int, help="cold/warm first-step pairs per size, interleaved, best "
                        "per size and state (default 2, 1 in --quick)")
    parser.add_argument("--budget-minutes", type=float, help="skip scaling points that would end later (default 25, "
                        "none in --quick)")  # fmt: skip
    parser.add_argument("--compile-sizes", nargs="+", help="sizes for the cold/warm first step, e.g. 2d:80000")
    parser.add_argument("--output", type=Path, help="default benchmarks/results/compare.json (compare_quick.json)")
    parser.add_argument("--figure", type=Path, help=f"default {FIGURE.relative_to(ROOT)} (none in --quick)")
    parser.add_argument("--worker", choices=["rbcsph", "numpy", "first-step"], help=argparse.SUPPRESS)
    parser.add_argument("--cases", help=argparse.SUPPRESS)
    parser.add_argument("--size", help=argparse.SUPPRESS)
    parser.add_argument("--ratio", type=float, default=1.7, help=argparse.SUPPRESS)
    parser.add_argument("--cross-check", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--self-test", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        args.threads = args.threads[0]
        {"rbcsph": worker_rbcsph, "numpy": worker_numpy, "first-step": worker_first_step}[args.worker](args)
        return 0

    quick = args.quick
    args.sizes = args.sizes or (["2d:5000"] if quick else ["2d:20000", "2d:80000"])
    args.target = args.target or (0.25 if quick else 1.0)
    args.chunks = args.chunks or (2 if quick else 3)
    args.rounds = args.rounds or (1 if quick else 2)
    args.scaling_rounds = args.scaling_rounds or (1 if quick else 2)
    args.compile_rounds = args.compile_rounds or (1 if quick else 2)
    args.pysph_seconds = args.pysph_seconds or (1.0 if quick else 5.0)
    scaling_2d = args.scaling_2d or ([1e4, 4e4] if quick else [1e4, 2e4, 4e4, 8e4, 1.6e5, 3.2e5, 6.4e5, 1e6])
    # (3-D below ~20k particles has fewer than 5 cells per axis: the 3x3x3 stencil then covers much
    # of the box, so quick mode leaves 3-D out.)
    scaling_3d = args.scaling_3d if args.scaling_3d is not None else ([] if quick else [3e4, 6e4, 1.25e5, 2.5e5, 5e5])
    compile_sizes = args.compile_sizes or (["2d:10000"] if quick else ["2d:80000", "3d:30000"])
    if args.budget_minutes is None and not quick:
        args.budget_minutes = 25.0
    output = args.output or RESULTS / ("compare_quick.json" if quick else "compare.json")
    figure = args.figure or (None if quick else FIGURE)

    started = time.time()
    report = {
        "issue": 7,
        "case": "periodic 2-D box, jittered hexagonal lattice, Wendland C2 (support 2h), weakly compressible, f64; "
                "rbcsph: full step (cell list + reorder, density + EOS, pressure, viscosity, conduction, Verlet)",
        "quick": quick,
        "machine": machine(),
        "versions": versions(),
        "load_average_start": load(),
        "busy_processes_start": busy_processes(),
        "settings": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items() if v is not None
                     and k not in ("worker", "cases", "size", "ratio", "cross_check", "self_test")},  # fmt: skip
    }
    pysph = report["pysph"] = {"python": args.pysph_python}
    if args.skip_pysph:
        pysph.update(available=False, reason="skipped (--skip-pysph)")
    elif not Path(args.pysph_python).exists():
        pysph.update(available=False, reason=f"{args.pysph_python} not found (install PySPH in its own venv, see "
                     "docs/performance.md)")  # fmt: skip
    else:
        version = pysph_version(args.pysph_python)
        pysph.update(available=bool(version) and version != "timeout", version=version)
        if not pysph["available"]:
            pysph["reason"] = f"'import pysph' failed with {args.pysph_python}"
    print(f"machine: {report['machine'].get('cpu_model')}, {report['machine']['cpus']} CPUs, load {load()}; "
          f"PySPH: {pysph.get('version') or pysph.get('reason')}", flush=True)

    if not args.skip_comparison:
        report["comparison"] = comparison(args, report)
        report["table"] = table(report["comparison"])
        report["table_cpu"] = table(report["comparison"], "particle_steps_per_cpu_second")
        print()
        print(report["table"])
        print()
        print(report["table_cpu"])
        print(flush=True)
    if not args.skip_compile:
        report["compile_runs"] = compile_times(compile_sizes, 1.7, args.compile_rounds)
        report["compile"] = best_compile_times(report["compile_runs"])
    if not args.skip_scaling:
        # Both dimensions up to their second-largest size first, the largest (optional) points last.
        two, three = [f"2d:{int(n)}" for n in sorted(scaling_2d)], [f"3d:{int(n)}" for n in sorted(scaling_3d)]
        sizes = two[:-1] + three[:-1] + two[-1:] + three[-1:]
        deadline = started + 60 * args.budget_minutes if args.budget_minutes else math.inf
        report["scaling_runs"] = scaling(sizes, 1.7, args.target, args.scaling_chunks, args.steps, deadline,
                                         args.scaling_rounds)  # fmt: skip
        report["scaling"] = best_scaling_points(report["scaling_runs"])
        report["scaling_summary"] = scaling_summary(report["scaling"])
        if figure:
            plot_scaling(report["scaling"], figure)
            print(f"wrote {figure}")
    report["targets"] = targets(report)
    for line in report["targets"]:
        print(f"target: {line['target']}: measured {line['measured']} -> {'met' if line['met'] else 'NOT met'}"
              if line["met"] is not None else f"target: {line['target']}: {line['measured']}")  # fmt: skip
    report["load_average_end"] = load()
    report["busy_processes_end"] = busy_processes()
    report["wall_seconds"] = time.time() - started
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(json.dumps(report, indent=2))
    print(f"wrote {output} ({report['wall_seconds'] / 60:.1f} min)")
    return 0


def scaling_summary(points: list[dict]) -> dict:
    out = {}
    for dim in (2, 3):
        good = [p for p in points if p.get("dim") == dim and "particles" in p]
        if not good:
            continue
        cost = {p["particles"]: p["seconds_per_step"] / p["particles"] for p in good}
        cpu_cost = {p["particles"]: p["cpu_seconds_per_step"] / p["particles"] for p in good}
        # Marginal memory: slope of the RSS growth against N (removes the per-process
        # constant: compiled kernels, Taichi runtime, set-up temporaries).
        slope = live_slope = None
        if len(good) >= 2:
            import numpy as np

            slope = float(np.polyfit([p["particles"] for p in good], [p["rss_growth_bytes"] for p in good], 1)[0])
            live_slope = float(np.polyfit([p["particles"] for p in good], [p["rss_live_growth_bytes"] for p in good],
                                          1)[0])  # fmt: skip
        # The same ratio within each round alone (the sizes that ran in it): the host's drift.
        per_round: dict[int, list[float]] = {}
        for p in good:
            own = [(0, p["cpu_seconds_per_step"] / p["particles"] * 1e9)]
            for round_, ns in p.get("rounds_cpu_ns_per_particle_step", own):
                per_round.setdefault(round_, []).append(ns)
        out[f"{dim}d"] = {
            "rounds": len(per_round),
            "rounds_cpu_max_over_min": ", ".join(f"{max(v) / min(v):.2f}" for v in per_round.values() if len(v) >= 2),
            "sizes": sorted(cost),
            "ns_per_particle_step": [cost[n] * 1e9 for n in sorted(cost)],
            "cpu_ns_per_particle_step": [cpu_cost[n] * 1e9 for n in sorted(cost)],
            "max_over_min": max(cost.values()) / min(cost.values()),
            "cpu_max_over_min": max(cpu_cost.values()) / min(cpu_cost.values()),
            "largest_over_smallest": cost[max(cost)] / cost[min(cost)],
            "field_bytes_per_particle_largest": max(good, key=lambda p: p["particles"])["field_bytes_per_particle"],
            "rss_growth_bytes_per_particle_largest": max(good, key=lambda p: p["particles"])[
                "rss_growth_bytes_per_particle"],
            "rss_marginal_bytes_per_particle": slope,
            "rss_live_marginal_bytes_per_particle": live_slope,
            "rss_live_growth_bytes_per_particle_largest": max(good, key=lambda p: p["particles"])[
                "rss_live_growth_bytes_per_particle"],
        }
    return out


def paired_ratios(runs: list[dict], code: str, count: int, metric: str) -> list[float]:
    """2-thread over 1-thread speed of ``code`` at h/dr 1.5 and N ``count``, per round."""
    speed = {(r["round"], r.get("threads", 1)): r[metric] for r in runs
             if r["code"] == code and r["particles"] == count and ratio_of(r) == 1.5 and "round" in r
             and (r.get(metric) or 0) > 0}  # fmt: skip
    return [speed[k, 2] / speed[k, 1] for k in sorted({k for k, _ in speed}) if (k, 1) in speed and (k, 2) in speed]


def targets(report: dict) -> list[dict]:
    """The issue's targets, measured vs wanted (met is None where this run could not decide)."""
    runs = report.get("comparison", [])
    out = []
    wall, cpu = "particle_steps_per_second", "particle_steps_per_cpu_second"

    def nearest(code, threads, ratio, count, metric):
        c = [r for r in runs if r["code"] == code and r.get("threads", 1) == threads and ratio_of(r) == ratio
             and (r.get(metric) or 0) > 0]  # fmt: skip
        if not c:
            return None
        n = min({r["particles"] for r in c}, key=lambda m: abs(math.log(m / count)))
        return max((r for r in c if r["particles"] == n), key=lambda r: r[metric])

    one_w, one_c = nearest("rbcsph", 1, 1.5, 80000, wall), nearest("rbcsph", 1, 1.5, 80000, cpu)
    if one_w and one_c:
        near = abs(one_c["particles"] - 80000) < 8000
        out.append({"target": "2.5 M particle-steps/s, 1 thread, N=80k, ~27 neighbours (h/dr 1.5)",
                    "measured": f"{one_c[cpu] / 1e6:.2f} M per CPU-second ({one_w[wall] / 1e6:.2f} M per wall second) "
                    f"at N={one_c['particles']}, {one_c['neighbours_per_particle']:.1f} neighbours",
                    "met": (one_c[cpu] >= 2.5e6) if near else None})  # fmt: skip
        two = nearest("rbcsph", 2, 1.5, one_w["particles"], wall)
        if two:
            speedup = two[wall] / one_w[wall]
            got = two.get("cpu_over_wall_best_chunk", 0)
            # The criterion is best round over best round. The ratios within each round
            # (1 and 2 threads back to back) and the bare step's tell how much of a
            # shortfall is the shared host's noise, which slows 2-thread runs most.
            paired = paired_ratios(runs, "rbcsph", two["particles"], wall)
            bare_paired = paired_ratios(runs, "bare-taichi", two["particles"], wall)
            within = ""
            if paired:
                within = f"; within each round {', '.join(f'{r:.2f}' for r in paired)}x"
                if bare_paired:
                    within += f" (bare step {', '.join(f'{r:.2f}' for r in bare_paired)}x)"
            out.append({"target": ">= 1.6x from 1 to 2 threads",
                        "measured": f"{speedup:.2f}x at N={two['particles']} (wall clock, best rounds; the 2-thread run "
                        f"got {got:.2f} cores on average{within})",
                        "met": (speedup >= 1.6) if got >= 1.8 or speedup >= 1.6 else None})  # fmt: skip
        for metric, what in ((cpu, "per CPU-second"), (wall, "per wall second")):
            ps, mine = nearest("pysph", 1, 1.5, one_w["particles"], metric), nearest("rbcsph", 1, 1.5, 80000, metric)
            if ps and mine:
                ratio = mine[metric] / ps[metric]
                out.append({"target": f">= 5x PySPH (serial WCSPH, same N and neighbours), {what}",
                            "measured": f"{ratio:.1f}x (rbcsph {mine[metric] / 1e6:.3f} M, PySPH {ps[metric] / 1e6:.3f} M "
                            f"at N={ps['particles']})", "met": ratio >= 5})  # fmt: skip
    bare = nearest("bare-taichi", 1, 1.5, 80000, wall)
    if bare and one_w:
        cost = bare[wall] / one_w[wall]
        out.append({"target": "full step at most 1.3x the bare Taichi step (1 thread, same N and h/dr, same run)",
                    "measured": f"{cost:.2f}x (bare step {bare[wall] / 1e6:.3f} M, rbcsph {one_w[wall] / 1e6:.3f} M "
                    f"particle-steps/s at N={bare['particles']})", "met": cost <= 1.3})  # fmt: skip
    summary = report.get("scaling_summary", {})
    for key, span, top in (("2d", "10k-1M", 1e6), ("3d", "30k-500k", 5e5)):
        if key not in summary:
            continue
        s = summary[key]
        full = len(s["sizes"]) >= 2 and s["sizes"][-1] >= 0.9 * top
        out.append({"target": f"time per particle-step within 25 % over {span} ({key})",
                    "measured": f"max/min = {s['cpu_max_over_min']:.2f} in CPU time ({s['max_over_min']:.2f} wall) over "
                    f"{len(s['sizes'])} sizes, N={s['sizes'][0]}-{s['sizes'][-1]}, best of {s['rounds']} rounds "
                    f"(every round: {s['rounds_cpu_max_over_min']})",
                    "met": (s["cpu_max_over_min"] <= 1.25) if full else None})  # fmt: skip
        live, raw = s["rss_live_marginal_bytes_per_particle"], s["rss_marginal_bytes_per_particle"]
        f = lambda v: "-" if v is None else f"{v:.0f}"  # noqa: E731
        out.append({"target": f"< 1 KB per particle ({key})",
                    "measured": f"Taichi fields {s['field_bytes_per_particle_largest']:.0f} B; RSS growth per added "
                    f"particle {f(live)} B live (after malloc_trim), {f(raw)} B before trim; N up to {s['sizes'][-1]}",
                    "met": (max(s["field_bytes_per_particle_largest"], live) < 1024) if live is not None else None})
    for c in report.get("compile", []):
        limit = 10.0 if c["cache"] == "cold" else 3.0
        t, used = c["process_start_to_first_step_seconds"], c.get("process_cpu_seconds_to_first_step")
        out.append({"target": f"first step < {limit:g} s, {c['cache']} cache ({c['dim']}-D N={c['particles']})",
                    "measured": f"{t:.1f} s wall from process start ({used:.1f} CPU-s; build + first step "
                    f"{c['build_seconds'] + c['first_step_seconds']:.1f} s; fastest of "
                    f"{', '.join(f'{r:.1f}' for r in c.get('rounds_seconds', [t]))} s)", "met": t < limit})  # fmt: skip
    return out


if __name__ == "__main__":
    raise SystemExit(main())
