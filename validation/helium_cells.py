"""The thesis's Gamma = 4 helium cells on the validated numerics, against the Boussinesq limit.

cases/helium_5K.toml (5.000 / 5.050 K, Ra 1.0e4, one diffusion time), helium_5K_ra1e5
(Ra 1.0e5, 30 t_ff) and helium_strong_nob (5 / 6 K, Ra 1.27e4, 36 t_ff), each run as
shipped. Each is compared with the steady Boussinesq state at its own Ra and Pr of
the roll pattern it reached (Newton's method from its final state, as in
closed_boxes.py). Near 5 K with dT = 0.05 K the cell is nearly Boussinesq
(alpha dT = 0.016); at 5 / 6 K it is not (density -23 %), and there the Boussinesq
state is a yardstick, not a reference. Reported beside Nu: the roll count, escapes,
the smallest pair distance, the centre-temperature shift and the boundary layers.

    python validation/helium_cells.py
"""

from __future__ import annotations

import time

import closed_boxes
import common
import numpy as np

#: case: (overrides as run, collocation grids (fine, coarse) of the Boussinesq state; None: the
#: run ends at 0.1 diffusion times, still transient, and no steady state is its reference)
CASES = {"helium_5K": ({}, ((80, 28), (64, 20))),
         "helium_5K_ra1e5": ({}, None),
         "helium_strong_nob": ({"render.every": 0}, ((80, 28), (64, 20)))}  # fmt: skip
#: The cells whose final temperature field docs/helium.md shows.
FIGURES = {"helium_5K", "helium_strong_nob"}


def main(argv=None):
    args = common.parser(__doc__.splitlines()[0]).parse_args(argv)
    runs = {name: common.CaseRun(name, common.CASES / f"{name}.toml", overrides, args.runs / "helium" / name)
            for name, (overrides, _) in CASES.items()}  # fmt: skip
    started = time.perf_counter()
    common.execute_all(list(runs.values()), args.workers, threads=args.threads, pack=args.carry)
    rows = {}
    for name, run in runs.items():
        summary = run.summary() or {}
        row = {"status": summary.get("status")}
        if row["status"] == "completed":
            for key in ("rayleigh", "prandtl", "nusselt_bottom_mean", "nusselt_top_mean", "nusselt_volume_mean",
                        "reynolds_mean", "escaped_max", "min_pair_distance_over_dr", "mach_max", "steps",
                        "wall_seconds", "wall_seconds_split", "particles", "non_boussinesq", "time", "git_commit"):
                row[key] = summary.get(key)
            state = np.load(run.out / "checkpoint.npz")
            fluid = state["kind"] == 0
            height = float(summary["case_resolved"]["cell"]["height"])
            row["rolls"] = closed_boxes.roll_count(state["position"][fluid], state["velocity"][fluid], height,
                                                   4.0 * height)  # fmt: skip
            grids = CASES[name][1]
            row["boussinesq"] = closed_boxes.nearest_steady_state(run, 4.0, grids) if grids else {"converged": False}
            fine = row["boussinesq"].get("fine")
            if fine and fine["rolls"] == row["rolls"]:
                plates = 0.5 * (row["nusselt_bottom_mean"] + row["nusselt_top_mean"])
                row["difference_from_boussinesq"] = plates / fine["nusselt"] - 1.0
        rows[name] = row
        print(name, {k: row.get(k) for k in ("rolls", "nusselt_bottom_mean", "nusselt_top_mean",
                                             "difference_from_boussinesq", "escaped_max")})  # fmt: skip
    common.write_results(args.results / "helium_cells.json", {"study": "helium_cells", "runs": rows,
                                                              "study_wall_seconds": time.perf_counter() - started})
    if not args.no_figures:
        draw_figures(runs, rows)
    return rows


def draw_figures(runs: dict, rows: dict) -> None:
    """The figures of docs/helium.md: final temperature fields, and Nu(t) of helium_5K beside
    the Boussinesq state of its roll pattern."""
    done = {name: run for name, run in runs.items() if rows[name]["status"] == "completed"}
    for name in sorted(FIGURES & done.keys()):
        common.final_state_figure(done[name], common.FIGURES / f"{name}_temperature.png")
    if "helium_5K" in done:
        fine = rows["helium_5K"].get("boussinesq", {}).get("fine") or {}
        reference = {"helium_5K": fine["nusselt"]} if fine.get("rolls") == rows["helium_5K"]["rolls"] else None
        common.nusselt_series_figure([done["helium_5K"]], common.FIGURES / "helium_5K_nusselt.png",
                                     "helium 5.000 / 5.050 K, Ra 1e4, Gamma 4", reference)  # fmt: skip


if __name__ == "__main__":
    main()
