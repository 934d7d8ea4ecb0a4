"""The GPU check of one device run (not a test): the shipped 2-D cases on the GPU against
the CPU, the quick start to its end, the step's throughput and the cold compile time.

    python benchmarks/gpu_check.py --arch cuda --out $OUT          # on the GPU machine (8 minutes)
    python benchmarks/gpu_check.py --arch cpu --quick --out /tmp/x  # the same script, tried here

Each run is a ``python -m rbcsph`` process (Taichi's arch is fixed at start-up): the
device runs one after another, the CPU references beside them, one thread each, on the
machine's other cores. Writes ``gpu_check.json`` into --out (benchmarks/gpu_check.sh
installs the project on a bare machine first; docs/performance.md, "On a GPU").
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Diagnostics compared between the device and the CPU, at the steps of COMPARE_STEPS.
QUANTITIES = ("kinetic_energy", "total_energy", "nusselt_bottom", "nusselt_top", "nusselt_volume")
COMPARE_STEPS = (100, 1000, 2000)
THROUGHPUT_SIZES = {"f64": ["2d:80000", "2d:1000000", "2d:4000000", "3d:1000000"],
                    "f32": ["2d:80000", "2d:1000000", "2d:4000000"]}  # fmt: skip


def two_d_cases() -> list[Path]:
    import tomllib

    return [p for p in sorted((ROOT / "cases").glob("*.toml")) if tomllib.loads(p.read_text()).get("dim") == 2]


def run_case(case: Path, arch: str, out: Path, steps: int | None, cache: Path) -> dict:
    """One case on ``arch`` (None steps: to its end); its diagnostics rows and summary."""
    command = [sys.executable, "-m", "rbcsph", str(case), "--arch", arch, "--out", str(out), "--no-progress",
               "--set", "render.every=0", "--set", f"output.diagnostics_every={min(100, steps or 100)}",
               *(["--max-steps", str(steps)] if steps else []), *(["--threads", "1"] if arch == "cpu" else [])]  # fmt: skip
    started = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, env={**os.environ,
                          "TI_OFFLINE_CACHE_FILE_PATH": str(cache)}, check=False)  # fmt: skip
    result = {"exit": done.returncode, "wall_seconds": time.perf_counter() - started}
    if done.returncode != 0:
        result["error"] = (done.stderr or done.stdout)[-500:]
        return result
    with open(out / "diagnostics.csv", newline="") as stream:
        result["rows"] = {int(row["step"]): {k: float(row[k]) for k in QUANTITIES} for row in csv.DictReader(stream)}
    summary = json.loads((out / "summary.json").read_text())
    result.update(particles=summary["particles"], steps=summary["steps"],
                  nusselt=[summary.get(f"nusselt_{s}_mean") for s in ("bottom", "top", "volume")])  # fmt: skip
    return result


def compare(device: dict, cpu: dict, steps) -> dict:
    """Relative differences device / CPU - 1 of QUANTITIES at ``steps`` (round-off growth)."""
    if device.get("exit") != 0 or cpu.get("exit") != 0:
        return {"failed": {"device": device.get("error"), "cpu": cpu.get("error")}}
    table = {"same_particle_count": device["particles"] == cpu["particles"]}
    for step in steps:
        if step in device["rows"] and step in cpu["rows"]:
            a, b = device["rows"][step], cpu["rows"][step]
            table[str(step)] = {k: (a[k] - b[k]) / abs(b[k]) if b[k] else a[k] - b[k] for k in QUANTITIES}
    return table


def cases_check(arch: str, steps: int, work: Path, cache: Path, workers: int, full_steps: int | None) -> dict:
    """Every 2-D case for ``steps`` on the device and the CPU, and the quick start to its end
    (or ``full_steps``)."""
    cases = two_d_cases()
    with ThreadPoolExecutor(max(1, workers)) as cpu_pool:  # the CPU references beside the device runs
        cpu_runs = {c.stem: cpu_pool.submit(run_case, c, "cpu", work / f"cpu_{c.stem}", steps, cache) for c in cases}
        quick_cpu = cpu_pool.submit(run_case, ROOT / "cases/quickstart.toml", "cpu", work / "cpu_full", full_steps, cache)
        device_runs = {c.stem: run_case(c, arch, work / f"device_{c.stem}", steps, cache) for c in cases}
        quick_device = run_case(ROOT / "cases/quickstart.toml", arch, work / "device_full", full_steps, cache)
        at = [s for s in COMPARE_STEPS if s <= steps] or [steps]
        report = {name: compare(device_runs[name], cpu_runs[name].result(), at) for name in device_runs}
        quick_cpu = quick_cpu.result()
    report["wall_seconds"] = {name: run.get("wall_seconds") for name, run in device_runs.items()}
    if quick_device.get("exit") == 0 and quick_cpu.get("exit") == 0:
        report["quickstart_full"] = {"nusselt_device": quick_device["nusselt"], "nusselt_cpu": quick_cpu["nusselt"],
                                     "relative": [a / b - 1 if a and b else None for a, b in
                                                  zip(quick_device["nusselt"], quick_cpu["nusselt"])]}  # fmt: skip
    return report


def throughput(arch: str, quick: bool, work: Path, cache: Path) -> dict:
    """The full validated step (the 'defaults' profile) at each size, f64 and f32, on ``arch``;
    its first step from an empty kernel cache is the cold compile."""
    found = {}
    for precision, sizes in THROUGHPUT_SIZES.items():
        sizes = ["2d:4000"] if quick else sizes
        out = work / f"throughput_{precision}.json"
        command = [sys.executable, str(ROOT / "benchmarks/throughput.py"), "--arch", arch, "--precision", precision,
                   "--threads", "1", "--profile", "defaults", "--rounds", "1", "--steps", "5" if quick else "20",
                   "--chunks", "2" if quick else "3", "--sizes", *sizes, "--output", str(out)]  # fmt: skip
        done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, check=False,
                              env={**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": str(cache / precision)})  # fmt: skip
        found[precision] = json.loads(out.read_text())["runs"] if done.returncode == 0 else {"error": done.stderr[-500:]}
    return found


def device_facts(arch: str) -> dict:
    facts = {"arch": arch}
    try:
        query = "name,driver_version,memory.total"
        done = subprocess.run(["nvidia-smi", f"--query-gpu={query}", "--format=csv,noheader"], capture_output=True,
                              text=True, timeout=30, check=False)  # fmt: skip
        facts["nvidia_smi"] = done.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        facts["nvidia_smi"] = None
    import taichi

    facts["taichi"] = ".".join(str(v) for v in taichi.__version__)
    return facts


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arch", default="cuda", choices=["cuda", "vulkan", "cpu"])
    parser.add_argument("--out", type=Path, required=True, help="where gpu_check.json goes")
    parser.add_argument("--steps", type=int, default=2000, help="steps of each 2-D case")
    parser.add_argument("--quick", action="store_true", help="20 steps, tiny throughput sizes: try the script")
    parser.add_argument("--cpu-workers", type=int, default=max(1, (os.cpu_count() or 2) - 2))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        work, cache = Path(tmp) / "runs", Path(tmp) / "kernel_cache"  # an empty cache: cold compiles
        report = {"device": device_facts(args.arch), "throughput": throughput(args.arch, args.quick, work, cache)}
        report["cases"] = cases_check(args.arch, 20 if args.quick else args.steps, work, cache, args.cpu_workers,
                                      40 if args.quick else None)  # fmt: skip
    report["wall_seconds"] = time.perf_counter() - started
    (args.out / "gpu_check.json").write_text(json.dumps(report, indent=1))
    print(json.dumps({k: report[k] for k in ("device", "wall_seconds")}, indent=1))
    print(f"wrote {args.out / 'gpu_check.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
