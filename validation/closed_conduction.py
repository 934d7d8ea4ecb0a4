"""Conduction and rest in closed boxes: the side walls against the periodic cell.

Ra = 1000 (below every box's onset), adiabatic no-slip side walls, started from the
conduction state at rest without any perturbation, for one diffusion time L^2 / kappa:
Gamma = 1, 2, 4 in 2-D at L/dr 24 and a cube in 3-D at L/dr 12 (beside a periodic 3-D
cell of the same lattice, for the lattice's own conductivity). Targets: plate
Nu = 1.000 +- 0.3 % at both plates; the heat from the plate per lattice column flat
within 1 % of its mean beyond one smoothing length from the side walls; the kinetic
energy within 10x of the floor that the periodic conduction cell (study 1,
validation/conduction.py, 1 % noise) reaches in one diffusion time, for the whole
second half of the run.

    python validation/closed_conduction.py [--quick]
"""

from __future__ import annotations

import math
import time

import common
import numpy as np

import conduction

CASE = common.CASES / "conduction.toml"
RAYLEIGH = 1000.0
BOXES = {"G1_N24": {"cell.aspect_ratio": 1.0}, "G2_N24": {"cell.aspect_ratio": 2.0},
         "G4_N24": {"cell.aspect_ratio": 4.0},
         "cube_N12": {"dim": 3, "cell.aspect_ratio": 1.0, "cell.depth_ratio": 1.0,
                      "resolution.particles_per_height": 12},
         # the 3-D lattice's own conductivity and floor, for the cube (same lattice, no side walls)
         "periodic3d_N12": {"dim": 3, "cell.sides": "periodic", "cell.aspect_ratio": 1.0, "cell.depth_ratio": 1.0,
                            "resolution.particles_per_height": 12}}  # fmt: skip


def box_run(name: str, extra: dict, root, quick: bool):
    overrides = {"resolution.particles_per_height": 16 if quick else 24, "cell.sides": "walls",
                 "fluid.rayleigh": RAYLEIGH, "initial.perturbation": "none", "output.diagnostics_every": 20,
                 **extra}  # fmt: skip
    diffusion_ff = math.sqrt(RAYLEIGH * 0.71)
    return common.convection_run(name, CASE, overrides, (0.25 if quick else 1.0) * diffusion_ff,
                                 root / "closed_conduction")


def plate_flux_profile(run) -> dict:
    """Heat from each plate per lattice column of the final state, over the conductive rate of
    a column, with the columns' centres over L (plate particles under a side wall conduct nothing)."""
    from rbcsph.build.simulation import build_simulation
    from rbcsph.config.case import load_case
    from rbcsph.output.files import load_checkpoint

    case = load_case(run.out / "case.resolved.toml")
    simulation = build_simulation(case, write=False, initialise=False)
    arrays, _ = load_checkpoint(run.out / "checkpoint.npz")
    g, fluid = simulation.geometry, simulation.fluid
    plate = simulation.plate[arrays["identity"]]
    heat = arrays["temperature"] * arrays["entropy_rate"]
    x = arrays["position"][:, 0]
    column = np.floor(x / g.spacings[0]).astype(int)
    conductive = fluid.conductivity * fluid.temperature_difference / g.height * g.spacings[0]
    if g.dim == 3:
        conductive *= g.widths[1]
    result = {"x_over_height": list((np.arange(g.layers[0]) + 0.5) * g.spacings[0] / g.height)}
    h = simulation.smoothing_length
    centres = (np.arange(g.layers[0]) + 0.5) * g.spacings[0]
    away = (centres > h) & (centres < g.widths[0] - h)
    for name, sign in (("bottom", -1.0), ("top", 1.0)):
        mine = (plate == (-1 if name == "bottom" else 1)) & (arrays["kind"] != 0) & (column >= 0) & (column < g.layers[0])
        flux = np.bincount(column[mine], weights=sign * heat[mine], minlength=g.layers[0]) / conductive
        result[name] = list(flux)
        result[f"{name}_flatness_beyond_h"] = float(np.max(np.abs(flux[away] / flux[away].mean() - 1.0)))
    result["smoothing_length_over_height"] = h / g.height
    return result


def analyse(run, floor: float | None) -> dict:
    row = common.nusselt_statistics(run, window_ff=5.0)
    if row["status"] != "completed":
        return row
    series = run.diagnostics()
    kinetic = series["kinetic_energy"]
    second_half = series["time"] >= 0.5 * series["time"][-1]
    row.update(kinetic_energy_final=float(kinetic[-1]), kinetic_energy_max_second_half=float(kinetic[second_half].max()),
               nusselt_bottom_final=float(series["nusselt_bottom"][-1]), nusselt_top_final=float(series["nusselt_top"][-1]),
               plate_flux=plate_flux_profile(run))  # fmt: skip
    if floor:
        row["kinetic_energy_over_periodic_floor"] = row["kinetic_energy_max_second_half"] / floor
    return row


def figure(rows: dict, floor_run, box_runs: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10.0, 4.0))
    for k, (name, row) in enumerate(rows.items()):
        if "plate_flux" not in row:
            continue
        flux = row["plate_flux"]
        x = np.asarray(flux["x_over_height"])
        width = x[-1] + x[0]
        left.plot(x / width, flux["bottom"], f"C{k}-", lw=1.0, label=f"{name} bottom")
        left.plot(x / width, flux["top"], f"C{k}:", lw=1.0)
        right.semilogy(box_runs[name].diagnostics()["time"] / 3.8, box_runs[name].diagnostics()["kinetic_energy"],
                       f"C{k}-", lw=1.0, label=name)  # fmt: skip
    floor = floor_run.diagnostics()
    right.semilogy(floor["time"] / 3.8, floor["kinetic_energy"], "k-", lw=0.8, label="periodic, 1 % noise")
    left.axhline(1.0, color="k", lw=0.5)
    left.set_xlabel("x / W")
    left.set_ylabel("plate heat per lattice column / conductive")
    left.set_title("bottom plate solid, top dotted", fontsize=8)
    left.set_ylim(0.9, 1.1)
    left.legend(fontsize=7)
    right.set_xlabel(r"$t\,\kappa / L^2$")
    right.set_ylabel("kinetic energy [J]")
    right.legend(fontsize=7)
    fig.suptitle("Closed boxes below onset (Ra 1000), from rest")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    print(f"wrote {path}")


def main(argv=None):
    args = common.parser(__doc__.splitlines()[0]).parse_args(argv)
    boxes = {name: box_run(name, extra, args.runs, args.quick) for name, extra in BOXES.items()
             if not (args.quick and name.endswith("N12"))}  # fmt: skip
    resolution = 16 if args.quick else 24
    floor_overrides = {"resolution.particles_per_height": resolution, "cell.aspect_ratio": 2.0158,
                       "fluid.rayleigh": RAYLEIGH, "output.diagnostics_every": 20}  # fmt: skip
    floor_run = common.convection_run(f"conduction_N{resolution}", conduction.CASE, floor_overrides,
                                      math.sqrt(RAYLEIGH * 0.71), args.runs / "conduction")  # study 1's run
    started = time.perf_counter()
    common.execute_all([floor_run, *boxes.values()], args.workers, threads=args.threads, pack=args.carry)
    floor = float(floor_run.diagnostics()["kinetic_energy"][-1]) if floor_run.done() else None
    rows = {name: analyse(run, floor) for name, run in boxes.items()}
    for name, row in rows.items():
        print(name, {k: row.get(k) for k in ("nusselt_bottom_final", "nusselt_top_final", "kinetic_energy_final",
                                            "kinetic_energy_over_periodic_floor")})  # fmt: skip
    common.write_results(args.results / ("closed_conduction_quick.json" if args.quick else "closed_conduction.json"), {
        "study": "closed_conduction", "quick": args.quick, "rayleigh": RAYLEIGH, "duration_diffusion_times": 1.0,
        "periodic_floor_kinetic_energy": floor, "runs": rows, "study_wall_seconds": time.perf_counter() - started})  # fmt: skip
    if not args.no_figures and not args.quick:
        figure(rows, floor_run, boxes, common.FIGURES / "validation_closed_conduction.png")
    return rows


if __name__ == "__main__":
    main()
