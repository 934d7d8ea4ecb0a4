"""Study 10 of the validation: the thesis's Gamma = 4 helium cell at Ra = 1e6 against its Boussinesq limit (issue 22).

cases/helium_5K_ra1e6.toml (CoolProp helium at 1e5 Pa, plates 5.050 / 5.000 K, L = 4.626 mm,
Pr 0.91, L/dr 64, 50 t_ff from random noise) as shipped, and the same cell with the linear
EOS and constant properties: helium's rho, alpha, c_p, mu, lambda at the plates' mean
temperature, hence the same Ra, Pr, alpha dT, sound speed, resolution and seed. The
difference between the two is what the real fluid adds: at alpha dT = 0.016 the density
is 1.6 % lower at the hot plate, mu and lambda 0.7-0.8 % higher, c_p 0.9 % lower
(docs/helium.md). Reported: Nu (last 20 t_ff, the case's averaging window), rolls,
escapes, the smallest pair distance, the largest empty circle between the final
particles (a void shows as one well above the ~0.9 dr of the disordered fluid), the
centre-temperature shift and the thermal boundary layers (rbcsph/run/summary.py,
non_boussinesq).

    python validation/helium_ra1e6.py [--workers 2]
"""

from __future__ import annotations

import time

import closed_boxes
import common
import numpy as np

CASE = common.CASES / "helium_5K_ra1e6.toml"
WINDOW = 20.0  # t_ff: output.average_window 0.4 of the case's 50 t_ff
ASPECT_RATIO = 4.0


def boussinesq_limit() -> dict:
    """Overrides that turn the helium case into the linear law with helium's properties at T_mean."""
    fluid = common.fluid_of(CASE)
    return {"fluid.eos": "linear", "fluid.density": fluid.density, "fluid.expansion": fluid.expansion,
            "fluid.heat_capacity": fluid.heat_capacity_p, "fluid.viscosity": fluid.viscosity,
            "fluid.conductivity": fluid.conductivity}  # fmt: skip


def largest_empty_circle(position: np.ndarray, width: float, height: float, spacing: float) -> dict:
    """Radius [dr] and place [L] of the largest circle free of particles (walls included),
    probed on a grid of spacing / 4 over the fluid's box."""
    from scipy.spatial import cKDTree

    x, z = np.meshgrid(np.arange(0.0, width, 0.25 * spacing), np.arange(0.0, height, 0.25 * spacing))
    probes = np.column_stack([x.ravel(), z.ravel()])
    distance, _ = cKDTree(position).query(probes)
    k = int(np.argmax(distance))
    return {"radius_over_dr": float(distance[k] / spacing), "x_over_L": float(probes[k, 0] / height),
            "z_over_L": float(probes[k, 1] / height)}


def empty_circles_of_outputs(out, width: float, height: float, spacing: float) -> list[dict]:
    """largest_empty_circle of every particle frame the run wrote (fluid and walls)."""
    import meshio

    walls = meshio.read(out / "walls_00000.vtu").points[:, :2]
    found = []
    for frame in sorted(out.glob("particles_*.vtu")):
        points = meshio.read(frame).points[:, :2]
        found.append({"frame": frame.name, **largest_empty_circle(np.vstack([points, walls]), width, height, spacing)})
    return found


def row_of(run: common.CaseRun) -> dict:
    row = common.nusselt_statistics(run, WINDOW)
    if row["status"] != "completed":
        return row
    summary = run.summary()
    for key in ("rayleigh", "prandtl", "min_pair_distance_over_dr", "non_boussinesq", "warnings"):
        row[key] = summary.get(key)
    state = np.load(run.out / "checkpoint.npz")
    fluid = state["kind"] == 0
    height = float(summary["case_resolved"]["cell"]["height"])
    row["rolls"] = closed_boxes.roll_count(state["position"][fluid], state["velocity"][fluid], height,
                                           ASPECT_RATIO * height)  # fmt: skip
    spacing = height / float(summary["case_resolved"]["resolution"]["particles_per_height"])
    row["largest_empty_circle"] = largest_empty_circle(state["position"], ASPECT_RATIO * height, height, spacing)
    row["largest_empty_circle_per_output"] = empty_circles_of_outputs(run.out, ASPECT_RATIO * height, height, spacing)
    nb = row["non_boussinesq"]
    if nb.get("boundary_layer_bottom") and nb.get("boundary_layer_top"):
        row["boundary_layer_asymmetry"] = nb["boundary_layer_bottom"] / nb["boundary_layer_top"] - 1.0
    return row


def main(argv=None):
    args = common.parser(__doc__.splitlines()[0]).parse_args(argv)
    runs = {"helium": common.CaseRun("helium", CASE, {}, args.runs / "helium_ra1e6" / "helium"),
            "boussinesq": common.CaseRun("boussinesq", CASE, {**boussinesq_limit(), "render.every": 0},
                                         args.runs / "helium_ra1e6" / "boussinesq")}  # fmt: skip
    started = time.perf_counter()
    common.execute_all(list(runs.values()), args.workers, threads=args.threads, pack=args.carry)
    rows = {name: row_of(run) for name, run in runs.items()}
    for name, row in rows.items():
        print(name, {k: row.get(k) for k in ("status", "rolls", "nusselt_bottom", "nusselt_top", "nusselt_volume",
                                             "escaped_max", "min_pair_distance_over_dr", "boundary_layer_asymmetry",
                                             "largest_empty_circle")})
    helium, limit = rows["helium"], rows["boussinesq"]
    comparison = {}
    if helium["status"] == limit["status"] == "completed":
        comparison = {
            "nusselt_plates_difference": helium["nusselt_plates"] / limit["nusselt_plates"] - 1.0,
            "centre_shift_over_dT": {n: rows[n]["non_boussinesq"]["centre_shift_over_dT"] for n in rows},
            "boundary_layer_asymmetry": {n: rows[n].get("boundary_layer_asymmetry") for n in rows},
            "same_rolls": helium["rolls"] == limit["rolls"],
        }  # fmt: skip
        print("helium vs Boussinesq limit:", comparison)
    common.write_results(args.results / "helium_ra1e6.json", {
        "study": "helium_ra1e6", "aspect_ratio": ASPECT_RATIO, "window_free_fall_times": WINDOW,
        "boussinesq_overrides": runs["boussinesq"].overrides, "runs": rows, "comparison": comparison,
        "study_wall_seconds": time.perf_counter() - started,
    })  # fmt: skip
    if not args.no_figures:
        common.nusselt_series_figure(list(runs.values()), common.FIGURES / "helium_ra1e6_nusselt.png",
                                     "Helium 5 K, Gamma = 4, Ra = 1e6: CoolProp helium and its Boussinesq limit")
        if helium["status"] == "completed":
            common.final_state_figure(runs["helium"], common.FIGURES / "helium_ra1e6_temperature.png")
    return rows


if __name__ == "__main__":
    main()
