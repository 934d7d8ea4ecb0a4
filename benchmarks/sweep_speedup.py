"""Wall time of a 4-member sweep on 2 workers against the same members run one after another
(docs/sweeps.md, "Measured").

Members: the quick start at 16 particles per height (810 particles, ~10,300 steps to
t_end = 2.5 s), Ra 3e3 and 1e4 x Pr 0.71 and 1.0, one Taichi thread each. "Sequential" is
the plain CLI run after run (what validation/ did by hand); "sweep" is ``rbcsph sweep
--workers N`` into a fresh folder. Rounds interleave the two, since this machine's load
moves from minute to minute; the kernel cache is warmed first and shared by both.

    python benchmarks/sweep_speedup.py [--rounds 2] [--out /tmp/sweep_speedup]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASE = str(ROOT / "cases" / "quickstart.toml")
FIXED = ["resolution.particles_per_height=16", "render.every=0", "output.interval=0.25"]
VARY = {"fluid.rayleigh": ["3e3", "1e4"], "fluid.prandtl": ["0.71", "1.0"]}


def _sets(overrides):
    return [a for o in overrides for a in ("--set", o)]


def _load() -> list[float]:
    return [float(v) for v in Path("/proc/loadavg").read_text().split()[:3]]


def sequential(out: Path) -> float:
    started = time.perf_counter()
    for ra in VARY["fluid.rayleigh"]:
        for pr in VARY["fluid.prandtl"]:
            member = out / f"fluid.rayleigh={ra},fluid.prandtl={pr}"
            subprocess.run([sys.executable, "-m", "rbcsph", "run", CASE, "--out", str(member), "--threads", "1",
                            "--no-progress", *_sets([*FIXED, f"fluid.rayleigh={ra}", f"fluid.prandtl={pr}"])],
                           check=True, capture_output=True, cwd=ROOT)  # fmt: skip
    return time.perf_counter() - started


def sweep(out: Path, workers: int) -> float:
    started = time.perf_counter()
    vary = [a for key, values in VARY.items() for a in ("--vary", f"{key}={','.join(values)}")]
    subprocess.run([sys.executable, "-m", "rbcsph", "sweep", CASE, "--out", str(out), *_sets(FIXED), *vary,
                    "--workers", str(workers), "--threads-per-run", "1"], check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - started


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--out", type=Path, default=Path("/tmp/sweep_speedup"))
    p.add_argument("--results", type=Path, default=ROOT / "benchmarks" / "results" / "sweep_speedup.json")
    args = p.parse_args(argv)
    shutil.rmtree(args.out, ignore_errors=True)
    cache = str(Path(os.environ.get("TMPDIR", "/tmp")) / f"rbcsph-ticache-{os.getuid()}")  # the sweep's default
    os.environ["TI_OFFLINE_CACHE_FILE_PATH"] = cache
    subprocess.run([sys.executable, "-m", "rbcsph", "run", CASE, "--out", str(args.out / "warm"), "--threads", "1",
                    "--no-progress", *_sets([*FIXED, "run.max_steps=5"])], check=True, capture_output=True, cwd=ROOT)
    runs = []
    for k in range(args.rounds):
        for kind, workers in (("sequential", 1), ("sweep", 2), ("sweep", 1)):
            before = _load()
            if kind == "sequential":
                seconds = sequential(args.out / f"sequential{k}")
            else:
                seconds = sweep(args.out / f"sweep{k}_w{workers}", workers)
            runs.append({"round": k, "kind": kind, "workers": workers, "seconds": seconds, "load_before": before,
                         "load_after": _load()})
            print(json.dumps(runs[-1]), flush=True)
    mean = {f"{r['kind']}_w{r['workers']}": [] for r in runs}
    for r in runs:
        mean[f"{r['kind']}_w{r['workers']}"].append(r["seconds"])
    ratios = [s["seconds"] / w["seconds"] for s, w in zip([r for r in runs if r["kind"] == "sequential"],
                                                          [r for r in runs if r["kind"] == "sweep" and r["workers"] == 2])]
    result = {"members": 4, "fixed": FIXED, "vary": VARY, "cores": os.cpu_count(), "runs": runs,
              "sequential_over_sweep_w2": ratios, "means": {k: sum(v) / len(v) for k, v in mean.items()},
              "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    args.results.parent.mkdir(parents=True, exist_ok=True)
    args.results.write_text(json.dumps(result, indent=2) + "\n")
    print(f"sequential / sweep on 2 workers: {', '.join(f'{r:.2f}' for r in ratios)}; wrote {args.results}")


if __name__ == "__main__":
    main()
