"""Study 3 of the validation: steady two-roll heat transport in the periodic cell (issue 5).

Width 2.0158 L (the critical wavelength), rigid isothermal plates, Pr = 0.71,
Boussinesq fluid (alpha dT = 0.05); the run starts from the conduction state
with the k_c = 3.117 / L roll mode (amplitude 0.05 dT) and goes on until the
two rolls are steady. Nu is the time average over the last WINDOW free-fall
times of the plate heat rates over lambda dT A / L and of the volume estimator;
reference: a spectral computation of this exact cell (issue 5).

    python validation/heat_transport.py [--quick] [--resolution 32] [--workers 2]
"""

from __future__ import annotations

import time

import common

CASE = common.CASES / "rbc_ra1e4.toml"
ASPECT = 2.0158
REFERENCE = {3000.0: 1.660, 5000.0: 2.110, 1.0e4: 2.652, 2.0e4: 3.235, 5.0e4: 4.158, 1.0e5: 4.988}
WINDOW = 15.0  # t_ff averaged over at the end of each run


def duration(rayleigh: float) -> float:
    """Run length in t_ff: near onset the rolls saturate and settle slowly (growth
    ~0.16 / t_ff at Ra = 3000 against 0.39 at 1e4, relaxation on the diffusion time)."""
    return 80.0 if rayleigh <= 5000.0 else 50.0


def periodic_run(rayleigh: float, resolution: int, root, smoothing_ratio: float | None = None, duration_ff=None):
    """The shared run of one (Ra, L/dr, h/dr): studies 3 and 5 reuse each other's runs.
    ``smoothing_ratio`` None: rbcsph's 2-D default."""
    smoothing_ratio = smoothing_ratio or common.SMOOTHING_RATIO
    overrides = {"fluid.rayleigh": rayleigh, "resolution.particles_per_height": resolution,
                 "cell.aspect_ratio": ASPECT, "output.diagnostics_every": 20}  # fmt: skip
    if smoothing_ratio != common.SMOOTHING_RATIO:
        overrides["resolution.smoothing_ratio"] = smoothing_ratio
    name = f"Ra{rayleigh:g}_N{resolution}" + ("" if smoothing_ratio == common.SMOOTHING_RATIO else f"_h{smoothing_ratio:g}")
    return common.convection_run(name, CASE, overrides, duration_ff or duration(rayleigh), root / "periodic")


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0])
    p.add_argument("--resolution", type=int, default=24, help="particles per height")
    p.add_argument("--rayleigh", type=float, nargs="+", choices=list(REFERENCE), default=list(REFERENCE))
    args = p.parse_args(argv)
    rayleighs = (5000.0,) if args.quick else tuple(args.rayleigh)
    resolution = 16 if args.quick else args.resolution
    runs = [periodic_run(ra, resolution, args.runs, duration_ff=30.0 if args.quick else None) for ra in rayleighs]
    started = time.perf_counter()
    common.execute_all(runs, args.workers, threads=args.threads, pack=args.carry)
    rows = common.reference_rows(runs, rayleighs, [REFERENCE[ra] for ra in rayleighs], 10.0 if args.quick else WINDOW)
    text = common.nusselt_table(rows)
    print(text)
    name = "heat_transport_quick.json" if args.quick else "heat_transport.json"
    common.write_results(args.results / name, {
        "study": "heat_transport_periodic", "quick": args.quick, "aspect_ratio": ASPECT, "prandtl": 0.71,
        "window_free_fall_times": WINDOW, "steadiness": "window half-means of each Nu within 1 %",
        "runs": rows, "table": text, "study_wall_seconds": time.perf_counter() - started,
    }, part=None if args.quick else f"N{resolution}")  # fmt: skip
    if not args.no_figures and not args.quick:
        common.nusselt_series_figure(runs, common.FIGURES / f"validation_heat_transport_N{resolution}.png",
                                     f"Periodic cell, Gamma = {ASPECT}, L/dr = {resolution}",
                                     {r.name: REFERENCE[ra] for ra, r in zip(rayleighs, runs)})  # fmt: skip
    return rows


if __name__ == "__main__":
    main()
