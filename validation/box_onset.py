"""Onset of convection in closed boxes of aspect ratio 1, 2 and 4.

Adiabatic no-slip side walls, rigid isothermal plates, Boussinesq fluid (alpha dT =
0.05, Pr = 0.71), L/dr 24. Each run is seeded with the critical mode's roll pattern,
cos(n pi x / W) sin(pi z / L) at 5e-3 dT (n the critical roll count of the linear
problem), at Ra = (0.9, 1.0, 1.1) Ra_c of the reference; the growth rate
sigma is half the slope of ln E_kin over [0.15, 0.6] diffusion times, where the
faster modes have decayed. Ra_c is where the line through sigma(Ra) crosses zero.
Nothing is subtracted: the kinetic energy is the whole flow, the background
included. The references are the linear problems of validation/reference.

    python validation/box_onset.py [--resolution 24] [--aspect-ratios 1 2 4] [--quick]
"""

from __future__ import annotations

import math
import time

import common
import numpy as np
from onset import growth_rate

CASE = common.CASES / "rbc_ra1e6_box.toml"
ASPECT_RATIOS = (1.0, 2.0, 4.0)
FACTORS = (0.9, 1.0, 1.1)
#: The reference's linear problem: Chebyshev grids (nx, nz) at which Ra_c is converged to
#: better than 0.01 % (validation/results/reference.json, "onset").
ONSET_GRIDS = {1.0: (24, 24), 2.0: (40, 20), 4.0: (64, 20)}
FIT = (0.15, 0.6)  # diffusion times


def critical(aspect_ratio: float) -> dict:
    """The box's onset from the reference solver's linear problem: {"rayleigh": Ra_c, "rolls": n}."""
    from validation.reference import grid, linear

    mode = linear.onset_modes(grid.box(aspect_ratio, *ONSET_GRIDS[aspect_ratio]), 1)[0]
    return {"rayleigh": float(mode.ra), "rolls": int(mode.rolls)}


def onset_run(aspect_ratio: float, rayleigh: float, rolls: int, resolution: int, root):
    diffusion_ff = math.sqrt(rayleigh * 0.71)
    overrides = {"fluid.rayleigh": rayleigh, "cell.aspect_ratio": aspect_ratio,
                 "resolution.particles_per_height": resolution, "initial.perturbation": "mode",
                 "initial.wavenumber": rolls * math.pi / aspect_ratio, "initial.amplitude": 5e-3,
                 "output.diagnostics_every": 10}  # fmt: skip
    name = f"G{aspect_ratio:g}_Ra{rayleigh:.0f}_N{resolution}"
    return common.convection_run(name, CASE, overrides, FIT[1] * diffusion_ff, root / "box_onset", outputs=4)


def reference_rate(aspect_ratio: float, rayleigh: float) -> float:
    """The linear problem's leading growth rate at Ra [kappa / L^2] (Pr 0.71)."""
    from validation.reference import grid, linear

    return float(linear.growth_rate(grid.box(aspect_ratio, *ONSET_GRIDS[aspect_ratio]), rayleigh, 0.71))


def figure(results: list, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for k, entry in enumerate(results):
        done = [r for r in entry["runs"] if "sigma" in r]
        ratio = [r["rayleigh"] / entry["reference_rayleigh_critical"] for r in done]
        ax.plot(ratio, [r["sigma"] for r in done], f"C{k}o", label=f"Gamma = {entry['aspect_ratio']:g}, rbcsph")
        ax.plot(ratio, [r["reference_sigma"] for r in done], f"C{k}--", lw=1.0, label="linear theory")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.axvline(1.0, color="k", lw=0.5)
    ax.set_xlabel("Ra / Ra_c (reference)")
    ax.set_ylabel(r"growth rate $\sigma$ [$\kappa / L^2$]")
    ax.set_title("Onset in closed boxes, L/dr = 24")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    print(f"wrote {path}")


def fitted_rate(run) -> dict:
    series = run.diagnostics()
    diffusion_time = run.overrides["run.t_end"] / FIT[1]
    sigma, residual = growth_rate(series["time"] / diffusion_time, series["kinetic_energy"], *FIT, power=2)
    return {"sigma": float(sigma), "fit_rms_log_residual": residual,
            "kinetic_energy_final": float(series["kinetic_energy"][-1])}


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0])
    p.add_argument("--resolution", type=int, default=24)
    p.add_argument("--aspect-ratios", type=float, nargs="+", default=list(ASPECT_RATIOS))
    args = p.parse_args(argv)
    resolution = 16 if args.quick else args.resolution
    gammas = (1.0,) if args.quick else tuple(args.aspect_ratios)
    plan = {gamma: critical(gamma) for gamma in gammas}
    runs = {(gamma, f): onset_run(gamma, f * ref["rayleigh"], ref["rolls"], resolution, args.runs)
            for gamma, ref in plan.items() for f in FACTORS}  # fmt: skip
    started = time.perf_counter()
    common.execute_all(list(runs.values()), args.workers, threads=args.threads, pack=args.carry)
    results = []
    for gamma, ref in plan.items():
        rows = []
        for f in FACTORS:
            run = runs[(gamma, f)]
            row = {"rayleigh": f * ref["rayleigh"], "run": run.name, "status": (run.summary() or {}).get("status")}
            if row["status"] == "completed":
                row.update(fitted_rate(run))
                row["reference_sigma"] = reference_rate(gamma, row["rayleigh"])
            rows.append(row)
        done = [r for r in rows if "sigma" in r]
        entry = {"aspect_ratio": gamma, "rolls": ref["rolls"], "reference_rayleigh_critical": ref["rayleigh"],
                 "runs": rows}  # fmt: skip
        if len(done) >= 2:
            slope, intercept = np.polyfit([r["rayleigh"] for r in done], [r["sigma"] for r in done], 1)
            entry["rayleigh_critical"] = float(-intercept / slope)
            entry["error"] = entry["rayleigh_critical"] / ref["rayleigh"] - 1.0
        results.append(entry)
        print(f"Gamma {gamma:g}: Ra_c {entry.get('rayleigh_critical', float('nan')):.1f} against {ref['rayleigh']:.1f}"
              f" ({100 * entry.get('error', float('nan')):+.2f} %); sigma "
              + ", ".join(f"{r.get('sigma', float('nan')):+.3f}" for r in rows))  # fmt: skip
    common.write_results(args.results / ("box_onset_quick.json" if args.quick else "box_onset.json"), {
        "study": "box_onset", "quick": args.quick, "prandtl": 0.71, "fit_diffusion_times": FIT,
        "boxes": results, "study_wall_seconds": time.perf_counter() - started},
        part=None if args.quick else f"N{resolution}")  # fmt: skip
    if not args.no_figures and not args.quick:
        figure(results, common.FIGURES / f"validation_box_onset_N{resolution}.png")
    return results


if __name__ == "__main__":
    main()
