"""Particle noise in a convecting cell: how much of the viscous dissipation is not the flow's.

Why Nu came out ~5 % low at h/dr = 1.7 at every resolution (docs/validation.md §5):
the particle velocities of a steady roll are the smooth flow plus particle-scale
noise, and the noise is dissipated by the same viscous operator. For the final
checkpoint of each run this script

* fits the fluid velocity and temperature with a smooth basis (Fourier modes
  cos/sin(2 pi m x / W), m <= 6, times Legendre polynomials of z, degree <= 14,
  by least squares) and reports the rms residual over the rms speed;
* evaluates the discrete viscous dissipation sum_pairs (d+2) mu V_a V_b
  ((v_a - v_b).e)^2 (-W'/r) of the fluid pairs once with the particle
  velocities and once with the smooth fit at the same positions: their ratio
  is the dissipation that goes into noise (1 = none);
* does the same for the conductive dissipation (temperature noise).

It reads runs of ``heat_transport.py`` / ``convergence.py`` (periodic cell only):

    python validation/particle_noise.py RUN_DIR [RUN_DIR ...]
    python validation/particle_noise.py            # the convergence study's Ra = 1e4 runs
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import common
import numpy as np
from numpy.polynomial import legendre
from scipy.spatial import cKDTree

from rbcsph.config.case import load_case

sys.path.insert(0, str(common.ROOT / "benchmarks" / "peers"))
from numpy_sph import Wendland  # the NumPy twin of rbcsph.sph.kernel.WendlandC2

MODES, DEGREE = 6, 14


def smooth_basis(x, z, width, height):
    """Columns cos/sin(2 pi m x / W) P_n(2 z / L - 1), m <= MODES, n <= DEGREE."""
    s = 2.0 * z / height - 1.0
    columns = []
    for m in range(MODES + 1):
        phase = 2.0 * np.pi * m * x / width
        for wave in (np.cos(phase),) if m == 0 else (np.cos(phase), np.sin(phase)):
            for n in range(DEGREE + 1):
                columns.append(wave * legendre.legval(s, np.eye(DEGREE + 1)[n]))
    return np.array(columns).T


def analyse(run_dir: Path) -> dict:
    case = load_case(run_dir / "case.resolved.toml")
    state = np.load(run_dir / "checkpoint.npz")
    height = case.cell.height
    width = case.cell.aspect_ratio * height
    h = case.resolution.smoothing_ratio * height / case.resolution.particles_per_height
    fluid = state["kind"] == 0
    x = state["position"][fluid].copy()
    x[:, 0] = np.mod(x[:, 0], width)
    volume = (state["mass"] / state["density"])[fluid]
    velocity, temperature = state["velocity"][fluid], state["temperature"][fluid]
    basis = smooth_basis(x[:, 0], x[:, 1], width, height)
    fit = lambda values: basis @ np.linalg.lstsq(basis, values, rcond=None)[0]
    smooth_velocity = np.stack([fit(velocity[:, 0]), fit(velocity[:, 1])], axis=1)
    smooth_temperature = fit(temperature)
    shifted = x - [0.0, x[:, 1].min()]
    pairs = cKDTree(shifted, boxsize=[width, 1e9 * height]).query_pairs(2.0 * h, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    r_ij = x[i] - x[j]
    r_ij[:, 0] -= width * np.round(r_ij[:, 0] / width)
    r = np.linalg.norm(r_ij, axis=1)
    weight = volume[i] * volume[j] * -Wendland(2, h).derivative_over_r(r)  # >= 0

    def viscous(v):
        return np.sum(weight * (np.sum((v[i] - v[j]) * r_ij, axis=1) / r) ** 2)

    def conductive(t):
        return np.sum(weight * (t[i] - t[j]) ** 2)

    speed = np.sqrt(np.mean(np.sum(velocity**2, axis=1)))
    return {
        "run": run_dir.name,
        "particles_per_height": case.resolution.particles_per_height,
        "smoothing_ratio": case.resolution.smoothing_ratio,
        "rayleigh": case.fluid.rayleigh,
        "time": float(json.loads(bytes(state["__metadata__"]).decode())["time"]),
        "velocity_noise_over_rms_speed": float(np.sqrt(np.mean(np.sum((velocity - smooth_velocity) ** 2, axis=1))) / speed),
        "temperature_noise_over_rms": float(np.std(temperature - smooth_temperature) / np.std(temperature)),
        "viscous_dissipation_ratio": float(viscous(velocity) / viscous(smooth_velocity)),
        "conductive_dissipation_ratio": float(conductive(temperature) / conductive(smooth_temperature)),
        "min_pair_distance_over_dr": float(r.min() * case.resolution.particles_per_height / height),
    }


def table(rows) -> str:
    lines = [("| run | L/dr | h/dr | velocity noise / rms speed | viscous dissipation, particles / smooth | "
              "temperature noise / rms | conductive dissipation ratio |"),
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        lines.append(f"| {r['run']} | {r['particles_per_height']} | {r['smoothing_ratio']:g} | "
                     f"{100 * r['velocity_noise_over_rms_speed']:.1f} % | {r['viscous_dissipation_ratio']:.3f} | "
                     f"{100 * r['temperature_noise_over_rms']:.2f} % | {r['conductive_dissipation_ratio']:.3f} |")  # fmt: skip
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="*", type=Path, help="run folders (default: the convergence study's)")
    p.add_argument("--study-runs", type=Path, default=common.RUNS, help="--runs of the convergence study")
    p.add_argument("--results", type=Path, default=common.RESULTS)
    args = p.parse_args(argv)
    folders = args.runs or sorted((args.study_runs.resolve() / "periodic").glob("Ra10000_N*"))
    folders = [f for f in folders if (f / "checkpoint.npz").exists()]
    if not folders:
        sys.exit("no run folders with a checkpoint.npz found")
    started = time.perf_counter()
    rows = [analyse(f) for f in folders]
    text = table(rows)
    print(text)
    common.write_results(args.results / "particle_noise.json", {
        "study": "particle_noise", "runs": rows, "table": text, "basis": {"fourier_modes": MODES, "legendre_degree": DEGREE},
        "study_wall_seconds": time.perf_counter() - started,
    })  # fmt: skip
    return rows


if __name__ == "__main__":
    main()
