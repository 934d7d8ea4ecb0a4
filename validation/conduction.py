"""Study 1 of the validation: conduction below onset (issue 5).

Ra = 1000 (below Ra_c = 1708), periodic cell of width 2.0158 L, random
temperature noise of 1e-2 dT on the conduction state. Over one diffusion time
L^2 / kappa the noise must decay: Nu at both plates 1.00 +- 1 %, the horizontally
averaged temperature linear within 0.5 % of dT, the kinetic energy falling to
the noise floor.

    python validation/conduction.py [--quick]
"""

from __future__ import annotations

import math
import time

import common
import numpy as np

CASE = common.CASES / "conduction.toml"


def analyse(run) -> dict:
    row = common.nusselt_statistics(run, window_ff=5.0)
    if row["status"] != "completed":
        return row
    series = run.diagnostics()
    kinetic = series["kinetic_energy"]
    row["kinetic_energy_max"] = float(kinetic.max())
    row["kinetic_energy_final"] = float(kinetic[-1])
    # Final state (the last checkpoint): slab-averaged fluid temperature against the linear profile.
    state = np.load(run.out / "checkpoint.npz")
    fluid = state["kind"] == 0
    z, temperature = state["position"][fluid, -1], state["temperature"][fluid]
    height, t_hot, t_cold = 0.01, 305.0, 295.0
    edges = np.linspace(0.0, height, 17)
    which = np.digitize(z, edges) - 1
    deviation = []
    for k in range(16):
        inside = which == k
        if inside.any():
            deviation.append(temperature[inside].mean() - (t_hot - (t_hot - t_cold) * z[inside].mean() / height))
    row["profile_max_deviation_over_dT"] = float(np.max(np.abs(deviation)) / (t_hot - t_cold))
    return row


def main(argv=None):
    args = common.parser(__doc__.splitlines()[0]).parse_args(argv)
    resolution = 16 if args.quick else 24
    overrides = {"resolution.particles_per_height": resolution, "cell.aspect_ratio": 2.0158,
                 "fluid.rayleigh": 1000.0, "output.diagnostics_every": 20}  # fmt: skip
    diffusion_ff = math.sqrt(1000.0 * 0.71)  # L^2 / kappa in t_ff
    run = common.convection_run(f"conduction_N{resolution}", CASE, overrides, diffusion_ff, args.runs / "conduction")
    started = time.perf_counter()
    common.execute_all([run], 1, threads=args.threads, pack=args.carry)
    row = analyse(run)
    print({k: row[k] for k in ("nusselt_bottom", "nusselt_top", "nusselt_volume", "profile_max_deviation_over_dT",
                               "kinetic_energy_max", "kinetic_energy_final") if k in row})  # fmt: skip
    common.write_results(args.results / ("conduction_quick.json" if args.quick else "conduction.json"), {
        "study": "conduction", "quick": args.quick, "rayleigh": 1000.0, "duration_diffusion_times": 1.0,
        "runs": [row], "study_wall_seconds": time.perf_counter() - started})  # fmt: skip
    return row


if __name__ == "__main__":
    main()
