"""How much artificial sound speed the Nusselt number needs.

The time step is the acoustic one, dt ~ h / c, so the run's cost is proportional to the
sound-speed factor c / U_ff. The default is max(20, sqrt(20 / (alpha dT))): Mach <= 0.05
and a hydrostatic compression g L / c^2 = 1 / (alpha dT f^2) <= 0.05 (docs/physics.md §4.4).
This study runs the same cells at several factors, with every other setting at its
default, and compares each Nu with the large-c limit:

- periodic cell, Ra 1e4 (the heat-transport study's cell, L/dr 24, seeded two rolls);
- square box, Ra 1e5 (L/dr 24, from noise) and Ra 1e6 (L/dr 48, seeded one roll);
- the periodic Ra 1e4 cell at helium's alpha dT (that of cases/helium_5K.toml, linear law:
  the Boussinesq limit), where the compression term, not the Mach number, sets the factor.

The large-c limit is taken as the Nu of the largest factor, and it counts as reached when
the two largest factors agree within 0.3 % (not only compressibility changes with c: the
repulsive terms scale with c^2, docs/method.md §4, so no single power of 1/f is assumed).
Where it is reached, the smallest factor whose Nu lies within 0.3 % of it is reported.

    python validation/sound_speed.py [--groups periodic box1e5 box1e6 helium] [--workers 2]
"""

from __future__ import annotations

import time

import common
from heat_transport import ASPECT, WINDOW
from square_box import CASE as BOX_CASE
from square_box import DURATION as BOX_DURATION
from square_box import ONE_ROLL

PERIODIC_CASE = common.CASES / "rbc_ra1e4.toml"
HELIUM_CASE = common.CASES / "helium_5K.toml"
#: Factors per group; the helium group starts where the pre-flight check's compression
#: limit (0.5) allows.
FACTORS = {"periodic": (8.0, 10.0, 14.0, 20.0, 28.0, 40.0), "box1e5": (8.0, 10.0, 14.0, 20.0, 28.0, 40.0, 56.0),
           "box1e6": (8.0, 10.0, 14.0, 20.0, 28.0), "helium": (16.0, 20.0, 28.0, 40.0, 56.0)}  # fmt: skip
TOLERANCE = 0.003


def helium_expansion() -> float:
    """alpha of a linear-law fluid with cases/helium_5K.toml's alpha dT at this cell's dT (10 K)."""
    helium = common.fluid_of(HELIUM_CASE)
    return helium.expansion * helium.temperature_difference / 10.0


def group_runs(group: str, root, expansion: float | None = None):
    """(runs, factors) of one group."""
    runs = []
    for factor in FACTORS[group]:
        tag = f"f{factor:g}"
        if group in ("periodic", "helium"):
            overrides = {"fluid.rayleigh": 1.0e4, "resolution.particles_per_height": 24,
                         "cell.aspect_ratio": ASPECT, "output.diagnostics_every": 20}  # fmt: skip
            if group == "helium":
                overrides["fluid.expansion"] = expansion
            case, duration = PERIODIC_CASE, 50.0
        else:
            rayleigh, resolution = (1.0e5, 24) if group == "box1e5" else (1.0e6, 48)
            overrides = {"fluid.rayleigh": rayleigh, "resolution.particles_per_height": resolution,
                         "output.diagnostics_every": 20, **(ONE_ROLL if rayleigh == 1.0e6 else {})}  # fmt: skip
            case, duration = BOX_CASE, BOX_DURATION[rayleigh]
        overrides["numerics.sound_speed_factor"] = factor
        runs.append(common.convection_run(f"{group}_{tag}", case, overrides, duration, root / "sound_speed"))
    return runs


def large_c_limit(factors, nusselt) -> tuple[float, float]:
    """(Nu of the largest factor, its relative change from the second largest)."""
    (_, second), (_, largest) = sorted(zip(factors, nusselt))[-2:]
    return largest, largest / second - 1.0


def summarise(group: str, runs) -> dict:
    rows = []
    for run, factor in zip(runs, FACTORS[group]):
        row = common.nusselt_statistics(run, WINDOW)
        row["sound_speed_factor"] = factor
        rows.append(row)
    done = [r for r in rows if r["status"] == "completed"]
    result = {"rows": rows}
    if len(done) == len(rows):
        limit, last_change = large_c_limit([r["sound_speed_factor"] for r in done], [r["nusselt_plates"] for r in done])
        for r in done:
            r["deviation_from_limit"] = r["nusselt_plates"] / limit - 1.0
        reached = abs(last_change) <= TOLERANCE
        # the smallest factor from which on every larger one stays within the tolerance
        within = None
        for r in sorted(done, key=lambda r: -r["sound_speed_factor"]):
            if abs(r["deviation_from_limit"]) > TOLERANCE:
                break
            within = r["sound_speed_factor"]
        result.update(large_c_limit=limit, last_change=last_change, limit_reached=reached,
                      smallest_factor_within_tolerance=within if reached else None)  # fmt: skip
    return result


def table(results: dict) -> str:
    lines = ["| cell | c / U_ff | Nu plates | Nu volume | spread | from the limit | steady | steps | wall s |",
             "|---|---:|---:|---:|---:|---:|---|---:|---:|"]  # fmt: skip
    for group, result in results.items():
        for r in result["rows"]:
            if r["status"] != "completed":
                lines.append(f"| {group} | {r['sound_speed_factor']:g} | {r['status']} | | | | | | |")
                continue
            deviation = r.get("deviation_from_limit")
            lines.append(f"| {group} | {r['sound_speed_factor']:g} | {r['nusselt_plates']:.4f} | {r['nusselt_volume']:.4f} | "
                         f"{100 * r['estimator_spread']:.2f} % | {'' if deviation is None else f'{100 * deviation:+.2f} %'} | "
                         f"{'yes' if r['steady'] else 'no'} | {r['steps']} | {r['wall_seconds']:.0f} |")  # fmt: skip
    return "\n".join(lines)


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0])
    p.add_argument("--groups", nargs="+", choices=list(FACTORS), default=list(FACTORS))
    args = p.parse_args(argv)
    expansion = helium_expansion() if "helium" in args.groups else None
    runs = {group: group_runs(group, args.runs, expansion) for group in args.groups}
    started = time.perf_counter()
    common.execute_all([run for group in args.groups for run in runs[group]], args.workers, threads=args.threads, pack=args.carry)
    results = {group: summarise(group, runs[group]) for group in args.groups}
    text = table(results)
    print(text)
    for group, result in results.items():
        print(f"{group}: large-c Nu {result.get('large_c_limit')} (last change {result.get('last_change')}, "
              f"reached: {result.get('limit_reached')}), smallest factor within {100 * TOLERANCE:g} %: "
              f"{result.get('smallest_factor_within_tolerance')}")
    common.write_results(args.results / "sound_speed.json", {
        "study": "sound_speed", "tolerance": TOLERANCE, "window_free_fall_times": WINDOW,
        "helium_expansion": expansion, "groups": results, "table": text,
        "study_wall_seconds": time.perf_counter() - started,
    })  # fmt: skip
    return results


if __name__ == "__main__":
    main()
