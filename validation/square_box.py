"""Study 4 of the validation: the square box with adiabatic side walls (issue 5).

Gamma = 1, no-slip adiabatic side walls, rigid isothermal plates, Pr = 0.71,
one roll from random noise. References (Ouertatani et al. 2008; a spectral
recomputation agrees): Nu = 2.158 (Ra = 1e4), 3.910 (1e5), 6.31 (1e6).
SmoothedParticles.jl's RBC example is this cell at Ra = 1e6 with 46k particles
and a support of 6.5 dr; it reports no Nusselt number.

At Ra = 1e6 the run ends once it is steady (run.steady_window: the halves of the last
20 t_ff agree within 2 % in each Nusselt estimator and in Re; at most 200 t_ff) and is
averaged over that window: the time to solution of issue 22 (docs/validation.md §4).

    python validation/square_box.py [--quick] [--resolution 32] [--rayleigh 1e6 --threads 2] [--from-noise]

writes results/square_box.json, one part per resolution (and "N48_from_noise" for a
Ra 1e6 run started from the case's random noise instead of the roll mode).
"""

from __future__ import annotations

import time

import common

CASE = common.CASES / "rbc_ra1e6_box.toml"
REFERENCE = {1.0e4: 2.158, 1.0e5: 3.910, 1.0e6: 6.31}
DURATION = {1.0e4: 60.0, 1.0e5: 120.0, 1.0e6: 200.0}  # t_ff; at Ra 1e6 the longest it may run
WINDOW = {1.0e4: 15.0, 1.0e5: 15.0, 1.0e6: 20.0}  # t_ff averaged over
#: Runs that end once steady over their WINDOW (rbcsph.run.steady, its default 2 % tolerance).
#: A 15 t_ff window of the Ra 1e6 box is too short for its estimators' noise: its halves move
#: by up to 3.4 % where nothing drifts (docs/validation.md §4).
STEADY = (1.0e6,)


#: Seeded with the one-roll mode cos(pi x / L) at 5 % dT, the state of the reference: a
#: Gamma = 1 cell at this Ra has more than one stable state, and from random noise the
#: run's state is the noise's to choose (results/square_box.json, part N48_from_noise:
#: square_box.py --from-noise; docs/validation.md §4).
ONE_ROLL = {"initial.perturbation": "mode", "initial.wavenumber": 3.141592653589793, "initial.amplitude": 0.05}
SEEDED = (1.0e6,)


def box_run(rayleigh, resolution, root, duration_ff, steady=False, from_noise=False):
    seeded = rayleigh in SEEDED and not from_noise
    overrides = {"fluid.rayleigh": rayleigh, "resolution.particles_per_height": resolution,
                 "output.diagnostics_every": 20, **(ONE_ROLL if seeded else {})}  # fmt: skip
    name = f"Ra{rayleigh:g}_N{resolution}" + ("_from_noise" if from_noise else "")
    return common.convection_run(name, CASE, overrides, duration_ff, root / "square_box",
                                 steady_window_ff=WINDOW[rayleigh] if steady else None)  # fmt: skip


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0])
    p.add_argument("--resolution", type=int, default=24)
    p.add_argument("--rayleigh", type=float, nargs="+", default=[1.0e4, 1.0e5])
    p.add_argument("--from-noise", action="store_true",
                   help="start from the case's random noise, not the roll mode, for the whole duration (no steady stop)")
    args = p.parse_args(argv)
    rayleighs = (1.0e4,) if args.quick else tuple(args.rayleigh)
    resolution = 16 if args.quick else args.resolution
    runs = [box_run(ra, resolution, args.runs, 60.0 if args.quick else DURATION[ra],
                    not (args.quick or args.from_noise) and ra in STEADY, args.from_noise)
            for ra in rayleighs]  # fmt: skip
    started = time.perf_counter()
    common.execute_all(runs, args.workers, threads=args.threads, pack=args.carry)
    rows = [common.reference_rows([run], [ra], [REFERENCE[ra]], 10.0 if args.quick else WINDOW[ra])[0]
            for run, ra in zip(runs, rayleighs)]  # fmt: skip
    text = common.nusselt_table(rows)
    print(text)
    name = "square_box_quick.json" if args.quick else "square_box.json"
    part = None if args.quick else f"N{resolution}" + ("_from_noise" if args.from_noise else "")
    common.write_results(args.results / name, {
        "study": "square_box", "quick": args.quick, "aspect_ratio": 1.0, "prandtl": 0.71, "threads": args.threads,
        "windows_free_fall_times": {f"{ra:g}": WINDOW[ra] for ra in rayleighs}, "runs": rows,
        "table": text, "smoothedparticles_jl": {"particles": 46000, "support_over_dr": 6.5, "nusselt": None},
        "study_wall_seconds": time.perf_counter() - started,
    }, part=part)  # fmt: skip
    if not args.no_figures and not args.quick:
        common.nusselt_series_figure(runs, common.FIGURES / f"validation_square_box_{part}.png",
                                     f"Square box, side walls, L/dr = {resolution}",
                                     {r.name: REFERENCE[ra] for ra, r in zip(rayleighs, runs)})  # fmt: skip
        if args.from_noise:  # the flow state it reached, which docs/validation.md §4 shows
            common.final_state_figure(runs[0], common.FIGURES / f"validation_square_box_{part}_temperature.png")
    return rows


if __name__ == "__main__":
    main()
