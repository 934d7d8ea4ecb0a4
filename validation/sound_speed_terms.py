"""What makes the periodic cell's Nu fall as the sound speed grows (docs/validation.md §8).

In sound_speed.py the periodic Ra 1e4 cell loses 0.7 % of Nu from c = 20 to 40 U_ff,
where compressibility can only shrink. Three terms of the scheme scale with c: the
repulsive core and wall barrier (D = 0.025 c^2, docs/method.md §4), the artificial
pressure (through P), and the time step (dt ~ h / c). Each is varied alone here, at
factors 20 and 40, on the same cell:

- the core's strength D set to its value at the other factor;
- the artificial pressure off;
- factor 20 at the time step of factor 40 (fixed dt);

and for every run (those of sound_speed.py's periodic group included) the particle
noise of the final state is measured as in particle_noise.py: the rms velocity residual
from a smooth fit over the rms speed, and the ratio of the viscous dissipation of the
particle velocities to that of the smooth fit. The same noise at rest: the kinetic-energy
floor of cases/conduction.toml (Ra 1e3, one diffusion time) at factors 10, 20 and 40.

    python validation/sound_speed_terms.py [--workers 2]
"""

from __future__ import annotations

import time

import common
import particle_noise
import sound_speed
from heat_transport import WINDOW

#: Mean dt of the periodic cell at factor 40 (its diagnostics), for the fixed-dt run at factor 20.
DT_AT_FACTOR_40 = 8.077e-05
REST_FACTORS = (10.0, 20.0, 40.0)


def core_strength(run: common.CaseRun, factor: float) -> float:
    """D that the default would give at ``factor``: 0.025 (factor U_ff)^2 (rbcsph/build/simulation.py)."""
    from rbcsph.build.simulation import LENNARD_JONES_STRENGTH_OVER_C2

    fluid = common.fluid_of(run.case, common.physical_overrides(run.overrides))
    return LENNARD_JONES_STRENGTH_OVER_C2 * (factor * fluid.free_fall_velocity) ** 2


def variants(base: dict[float, common.CaseRun], root) -> list[tuple[str, float, common.CaseRun]]:
    """(what changed, factor, run) of each single-term variant."""
    changes = [("core D of factor 40", 20.0, {"numerics.lennard_jones_strength": core_strength(base[20.0], 40.0)}),
               ("core D of factor 20", 40.0, {"numerics.lennard_jones_strength": core_strength(base[40.0], 20.0)}),
               ("artificial pressure off", 20.0, {"numerics.artificial_pressure": 0.0}),
               ("artificial pressure off", 40.0, {"numerics.artificial_pressure": 0.0}),
               ("dt of factor 40", 20.0, {"numerics.dt": DT_AT_FACTOR_40})]  # fmt: skip
    names = ["core40", "core20", "ap0", "ap0", "dt40"]
    found = []
    for name, (what, factor, extra) in zip(names, changes):
        run = base[factor]
        found.append((what, factor, common.CaseRun(f"{run.name}_{name}", run.case, {**run.overrides, **extra},
                                                   root / "sound_speed" / f"{run.name}_{name}")))  # fmt: skip
    return found


def main(argv=None):
    args = common.parser(__doc__.splitlines()[0]).parse_args(argv)
    base = dict(zip(sound_speed.FACTORS["periodic"], sound_speed.group_runs("periodic", args.runs)))
    runs = [("default", factor, run) for factor, run in base.items()] + variants(base, args.runs)
    started = time.perf_counter()
    rest = {f: common.CaseRun(f"conduction_f{f:g}", common.CASES / "conduction.toml",
                              {"numerics.sound_speed_factor": f, "render.every": 0},
                              args.runs / "sound_speed" / f"conduction_f{f:g}") for f in REST_FACTORS}  # fmt: skip
    common.execute_all([run for _, _, run in runs] + list(rest.values()), args.workers, threads=args.threads, pack=args.carry)
    rows = []
    for what, factor, run in runs:
        row = {"change": what, "sound_speed_factor": factor, **common.nusselt_statistics(run, WINDOW)}
        if row["status"] == "completed":
            row["noise"] = particle_noise.analyse(run.out)
        rows.append(row)
    lines = ["| c / U_ff | change | Nu plates | velocity noise / rms speed | viscous dissipation, particles / smooth |",
             "|---:|---|---:|---:|---:|"]  # fmt: skip
    for r in rows:
        if r["status"] != "completed":
            lines.append(f"| {r['sound_speed_factor']:g} | {r['change']} | {r['status']} | | |")
            continue
        n = r["noise"]
        lines.append(f"| {r['sound_speed_factor']:g} | {r['change']} | {r['nusselt_plates']:.4f} | "
                     f"{100 * n['velocity_noise_over_rms_speed']:.1f} % | {n['viscous_dissipation_ratio']:.3f} |")  # fmt: skip
    text = "\n".join(lines)
    print(text)
    floors = {}
    for factor, run in rest.items():
        if (run.summary() or {}).get("status") == "completed":
            series = run.diagnostics()
            late = series["time"] >= 0.7 * series["time"][-1]
            floors[f"{factor:g}"] = float(series["kinetic_energy"][late].mean())
    print("kinetic-energy floor at rest (last 30 %), J:", floors)
    common.write_results(args.results / "sound_speed_terms.json", {
        "study": "sound_speed_terms", "window_free_fall_times": WINDOW, "runs": rows, "table": text,
        "rest_kinetic_energy_floor": floors,
        "study_wall_seconds": time.perf_counter() - started,
    })  # fmt: skip
    return rows


if __name__ == "__main__":
    main()
