"""Study 6 of the validation: the thesis regime (issue 5).

cases/thesis_plumes.toml: Gamma = 4 with side walls, stiffened-gas air, Ra = 1e6,
Pr = 0.71, dT = 40 K (alpha dT = 0.14: not Boussinesq). The thesis (ch. 4)
reports plumes rising from the hot plate, then lateral rolls after a transient.
This study runs it, renders temperature frames and plots Nu(t); there is no
reference number.

    python validation/thesis_plumes.py [--quick] [--resolution 32]
"""

from __future__ import annotations

import shutil
import time

import common

CASE = common.CASES / "thesis_plumes.toml"
DURATION = 35.0  # t_ff


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0])
    p.add_argument("--resolution", type=int, default=32)
    args = p.parse_args(argv)
    resolution = 24 if args.quick else args.resolution
    duration = 10.0 if args.quick else DURATION
    overrides = {"resolution.particles_per_height": resolution, "output.diagnostics_every": 20}
    run = common.convection_run(f"plumes_N{resolution}", CASE, overrides, duration, args.runs / "thesis_plumes",
                                outputs=14)  # fmt: skip
    if not args.quick:
        run.overrides["render.every"] = 2  # 7 frames of temperature and velocity
    started = time.perf_counter()
    common.execute_all([run], 1, threads=args.threads, pack=args.carry)
    row = common.nusselt_statistics(run, window_ff=0.3 * duration, steady_tolerance=0.05)
    print({k: row.get(k) for k in ("nusselt_bottom", "nusselt_top", "nusselt_volume", "steady", "mach_max",
                                    "escaped_max", "wall_seconds")})  # fmt: skip
    common.write_results(args.results / ("thesis_plumes_quick.json" if args.quick else "thesis_plumes.json"), {
        "study": "thesis_plumes", "quick": args.quick, "duration_free_fall_times": duration, "runs": [row],
        "study_wall_seconds": time.perf_counter() - started})  # fmt: skip
    if not args.no_figures and not args.quick:
        common.nusselt_series_figure([run], common.FIGURES / "validation_thesis_plumes_nusselt.png",
                                     f"Thesis plumes case, Gamma = 4, Ra = 1e6, L/dr = {resolution}")
        frames = sorted(run.out.glob("frames/temperature_*.png")) or sorted(run.out.glob("**/temperature*.png"))
        for k, frame in enumerate(frames[:: max(1, len(frames) // 4)][:4]):
            target = common.FIGURES / f"validation_thesis_plumes_{k}.png"
            shutil.copyfile(frame, target)
            print(f"wrote {target} (from {frame.name})")
    return row


if __name__ == "__main__":
    main()
