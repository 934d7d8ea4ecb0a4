"""Particle shifting against the particle noise (numerics.particle_shifting, docs/method.md §4).

The noise of the particle velocities costs Nu (docs/validation.md §5, §8): in the periodic
Ra 1e4 cell at c = 20 U_ff a share of 6.9 % of the viscous dissipation goes into it, and
more as c grows. The shifting moves each fluid particle by -A h |v| dt grad C at the end
of a step, down the gradient of the kernel sum of volumes C (no Taylor correction of
the carried fields). Its coefficient A is varied here on the cells of sound_speed.py and
square_box.py, every other setting at the default:

- the periodic cell at Ra 1e4 (L/dr 24, seeded two rolls), c = 20 U_ff at A = 0, 0.5, 1, 2
  and c = 40 U_ff at A = 0, 1, with the particle noise of the final state (particle_noise.py);
- the square box at Ra 1e4 and 1e5 (L/dr 24, from noise) at A = 0 and 2;
- the closed boxes of Gamma 2 and 4 at Ra 1e4 (closed_boxes.py) at A = 0 and 2, each against
  the steady state of the roll state it reaches.

    python validation/particle_shifting.py [--workers 2]
"""

from __future__ import annotations

import time

import closed_boxes
import common
import particle_noise
import sound_speed
import square_box
from heat_transport import WINDOW as PERIODIC_WINDOW

PERIODIC = {20.0: (0.0, 0.5, 1.0, 2.0), 40.0: (0.0, 1.0)}  # sound-speed factor: A
BOX = {1.0e4: (0.0, 2.0), 1.0e5: (0.0, 2.0)}  # Ra: A
WIDE_BOXES = {2.0: (0.0, 2.0), 4.0: (0.0, 2.0)}  # aspect ratio at Ra 1e4: A
PERIODIC_REFERENCE = 2.652  # docs/validation.md §3


def with_shifting(run: common.CaseRun, shifting: float, name: str, root) -> common.CaseRun:
    overrides = {**run.overrides, "numerics.particle_shifting": shifting}  # explicit: A = 0 is not the default
    return common.CaseRun(name, run.case, overrides, root / "particle_shifting" / name)


def main(argv=None):
    args = common.parser(__doc__.splitlines()[0]).parse_args(argv)
    base = dict(zip(sound_speed.FACTORS["periodic"], sound_speed.group_runs("periodic", args.runs)))
    rows = []
    for factor, shiftings in PERIODIC.items():
        for a in shiftings:
            run = with_shifting(base[factor], a, f"periodic_f{factor:g}_A{a:g}", args.runs)
            rows.append({"cell": "periodic, Ra 1e4", "sound_speed_factor": factor, "shifting": a, "run": run,
                         "reference": PERIODIC_REFERENCE, "window": PERIODIC_WINDOW})  # fmt: skip
    for rayleigh, shiftings in BOX.items():
        box = square_box.box_run(rayleigh, 24, args.runs, square_box.DURATION[rayleigh])
        for a in shiftings:
            run = with_shifting(box, a, f"box_Ra{rayleigh:g}_A{a:g}", args.runs)
            rows.append({"cell": f"square box, Ra {rayleigh:g}", "sound_speed_factor": 20.0, "shifting": a, "run": run,
                         "reference": square_box.REFERENCE[rayleigh], "window": square_box.WINDOW})  # fmt: skip
    for aspect_ratio, shiftings in WIDE_BOXES.items():
        box = closed_boxes.box_run(aspect_ratio, 24, args.runs, closed_boxes.DURATION)
        for a in shiftings:
            run = with_shifting(box, a, f"box_G{aspect_ratio:g}_A{a:g}", args.runs)
            rows.append({"cell": f"box Gamma {aspect_ratio:g}, Ra 1e4", "sound_speed_factor": 20.0, "shifting": a,
                         "run": run, "aspect_ratio": aspect_ratio, "window": closed_boxes.WINDOW})  # fmt: skip
    started = time.perf_counter()
    common.execute_all([r["run"] for r in rows], args.workers, threads=args.threads, pack=args.carry)
    results = []
    lines = ["| cell | c / U_ff | A | Nu plates | error | Nu volume | spread | velocity noise | dissipation ratio |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
    for r in rows:
        run = r.pop("run")
        stats = common.nusselt_statistics(run, r.pop("window"))
        row = {**r, **stats}
        if stats["status"] == "completed" and "aspect_ratio" in r:  # the reference of the roll state reached
            row.update(closed_boxes.roll_state_reference(run, r["aspect_ratio"]))
        if stats["status"] == "completed" and row["reference"] is not None:
            row["error"] = stats["nusselt_plates"] / row["reference"] - 1.0
            if r["cell"].startswith("periodic"):
                row["noise"] = particle_noise.analyse(run.out)
            noise = row.get("noise")
            lines.append(f"| {r['cell']} | {r['sound_speed_factor']:g} | {r['shifting']:g} | {stats['nusselt_plates']:.4f} | "
                         f"{100 * row['error']:+.2f} % | {stats['nusselt_volume']:.4f} | {100 * stats['estimator_spread']:.2f} % | "
                         + (f"{100 * noise['velocity_noise_over_rms_speed']:.1f} % | {noise['viscous_dissipation_ratio']:.3f} |"
                            if noise else " | |"))  # fmt: skip
        else:
            state = stats["status"] if stats["status"] != "completed" else f"{row.get('rolls')} rolls, no reference"
            lines.append(f"| {r['cell']} | {r['sound_speed_factor']:g} | {r['shifting']:g} | {state} | | | | | |")
        results.append(row)
    text = "\n".join(lines)
    print(text)
    common.write_results(args.results / "particle_shifting.json", {
        "study": "particle_shifting", "runs": results, "table": text,
        "study_wall_seconds": time.perf_counter() - started,
    })  # fmt: skip
    return results


if __name__ == "__main__":
    main()
