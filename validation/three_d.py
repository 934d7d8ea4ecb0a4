"""3-D: the periodic roll cell against the 2-D rolls, and the closed cube.

cases/rbc3d_rolls.toml (periodic 2.0158 L x 1 L, Ra 5000, seeded rolls) must give the
Nu of the 2-D two-roll state of the same cell, 2.1103 (validation/reference);
cases/rbc3d_cube.toml (a cube with adiabatic side walls, Ra 1e4, from noise) must give
the Nu of the steady roll of the cube, the stable one with its axis parallel to a side
wall, 1.94090 (validation/results/reference_cube.json, from validation/reference/cube.py);
its roll axis is measured from the angular momentum of the final state. Both at the
3-D defaults (bcc, L/dr 12, h/dr 2.0), Nu averaged over the case's own window (the last
quarter of 56 t_ff). The cube's onset from the growth rates of the kinetic energy at
0.9 and 1.1 x 3389 (J. Phys. Soc. Jpn. 72, 197 (2003); the reference solver: 3388.7),
as validation/box_onset.py does. Reports the cost per particle-step.

    python validation/three_d.py
"""

from __future__ import annotations

import json
import math
import time

import common
import numpy as np
from box_onset import fitted_rate

REFERENCE_CUBE = json.loads((common.RESULTS / "reference_cube.json").read_text())
#: Nu of the 2-D two-roll cell and of the cube's stable roll (the reference solvers).
CASES = {"rolls": (common.CASES / "rbc3d_rolls.toml", 2.1103),
         "cube": (common.CASES / "rbc3d_cube.toml",
                  round(REFERENCE_CUBE["states"]["side_parallel_seed"]["richardson"]["nu_bottom"]["value"], 5))}  # fmt: skip
#: The cube's onset with insulating side walls (J. Phys. Soc. Jpn. 72, 197 (2003)): one global roll;
#: the runs sit at 0.9 and 1.1 times it.
CUBE_CRITICAL = 3389.0
CUBE_CRITICAL_COMPUTED = round(REFERENCE_CUBE["onset"]["richardson"]["value"], 1)
ONSET_FACTORS = (0.9, 1.1)


def roll_axis_angle(run) -> float:
    """Horizontal direction [deg] of the fluid's angular momentum about the cell centre in the
    final state: 0 or 90 for a roll along a side wall, 45 or 135 along a diagonal."""
    state = np.load(run.out / "checkpoint.npz")
    fluid = state["kind"] == 0
    position, velocity, mass = (state[name][fluid] for name in ("position", "velocity", "mass"))
    momentum = np.sum(mass[:, None] * np.cross(position - position.mean(axis=0), velocity), axis=0)
    return float(np.degrees(np.arctan2(momentum[1], momentum[0])) % 180.0)


def cube_onset_run(factor: float, root):
    """The cube seeded with the one-roll pattern cos(pi x / L) sin(pi z / L) at 5e-3 dT, as
    box_onset.py does in 2-D, for 0.6 diffusion times."""
    rayleigh = factor * CUBE_CRITICAL
    overrides = {"fluid.rayleigh": rayleigh, "initial.perturbation": "mode", "initial.wavenumber": math.pi,
                 "initial.amplitude": 5e-3, "output.diagnostics_every": 10}  # fmt: skip
    return common.convection_run(f"cube_onset_{factor:g}", CASES["cube"][0], overrides,
                                 0.6 * math.sqrt(rayleigh * 0.71), root / "three_d", outputs=4)


def main(argv=None):
    args = common.parser(__doc__.splitlines()[0]).parse_args(argv)
    runs = {name: common.CaseRun(name, case, {"render.every": 0}, args.runs / "three_d" / name)
            for name, (case, _) in CASES.items()}  # fmt: skip
    started = time.perf_counter()
    common.execute_all(list(runs.values()), args.workers, threads=args.threads, pack=args.carry)
    rows = {}
    for name, run in runs.items():
        summary = run.summary() or {}
        row = {"status": summary.get("status"), "reference": CASES[name][1]}
        if row["status"] == "completed":
            for key in ("nusselt_bottom_mean", "nusselt_top_mean", "nusselt_volume_mean", "reynolds_mean", "particles",
                        "fluid_particles", "steps", "wall_seconds", "wall_seconds_split", "escaped_max",
                        "min_pair_distance_over_dr", "mach_max", "git_commit"):
                row[key] = summary.get(key)
            row["microseconds_per_particle_step"] = 1e6 * row["wall_seconds"] / (row["particles"] * row["steps"])
            plates = 0.5 * (row["nusselt_bottom_mean"] + row["nusselt_top_mean"])
            row["nusselt_plates"] = plates
            if row["reference"]:
                row["error"] = plates / row["reference"] - 1.0
            if name == "cube":
                row["roll_axis_angle_deg"] = roll_axis_angle(run)
        rows[name] = row
        print(name, row)
    onset_runs = [cube_onset_run(f, args.runs) for f in ONSET_FACTORS]
    common.execute_all(onset_runs, args.workers, threads=args.threads, pack=args.carry)
    onset = {"reference_rayleigh_critical": CUBE_CRITICAL, "computed_rayleigh_critical": CUBE_CRITICAL_COMPUTED,
             "runs": []}  # fmt: skip
    for factor, run in zip(ONSET_FACTORS, onset_runs):
        entry = {"rayleigh": factor * CUBE_CRITICAL, "status": (run.summary() or {}).get("status")}
        if entry["status"] == "completed":
            entry.update(fitted_rate(run))
        onset["runs"].append(entry)
    done = [r for r in onset["runs"] if "sigma" in r]
    if len(done) == 2:
        slope, intercept = np.polyfit([r["rayleigh"] for r in done], [r["sigma"] for r in done], 1)
        onset["rayleigh_critical"] = float(-intercept / slope)
        onset["error"] = onset["rayleigh_critical"] / CUBE_CRITICAL - 1.0
        onset["error_computed"] = onset["rayleigh_critical"] / CUBE_CRITICAL_COMPUTED - 1.0
    print("cube onset", onset)
    common.write_results(args.results / "three_d.json", {"study": "three_d", "runs": rows, "cube_onset": onset,
                                                         "study_wall_seconds": time.perf_counter() - started})
    return rows


if __name__ == "__main__":
    main()
