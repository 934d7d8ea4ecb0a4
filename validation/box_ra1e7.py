"""Study 9 of the validation: the square box at Ra = 1e7, Pr = 0.7, at two resolutions (issue 22).

Gamma = 1, no-slip on all four walls, isothermal plates, adiabatic side walls, Pr = 0.7,
seeded with the one-roll mode as the Ra = 1e6 box (square_box.py). Published DNS of this
configuration (docs/validation.md §9): Nu = 11.37 (Zhang, Zhou & Sun, J. Fluid Mech. 814,
165-184, 2017, table 1: fourth-order finite differences, 257^2 grid) and about 11.4
(He et al., Chin. Phys. B 30, 094701, 2021). With Nu ~ 11.4 the thermal boundary layer is
L / 23: 4.2 particles across it at L/dr = 96 and 5.6 at 128. The large roll reverses now
and then (about once per 100 t_ff at L/dr 96), so a run goes on until the halves of its
last 100 t_ff agree within 2 % in each Nusselt estimator and in Re (run.steady_window), at
most 600 t_ff, and is averaged over that window. A run is hours to a day on one core,
checkpointed every 5 t_ff; an interrupted study resumes where it stopped, and a run of an
earlier, shorter study is continued (rbcsph/sweep/member.py: plan, "extend").
Where a run must move to another machine or checkout before it ends (a scratch folder that
does not survive), stop the study (SIGTERM; each run writes its checkpoint), then
``--carry`` packs the unfinished runs into validation/carried/ (about 3 MB each, to
commit); the next start restores them and resumes, and drops them once they complete.

    python validation/box_ra1e7.py [--resolutions 96 128] [--workers 2] [--carry]

writes results/box_ra1e7.json (parts N96 and N128) and a figure per resolution.
"""

from __future__ import annotations

import time

import common
from square_box import CASE, ONE_ROLL

RAYLEIGH = 1.0e7
PRANDTL = 0.7
REFERENCE = 11.37
REFERENCE_SOURCES = [
    {"nusselt": 11.37, "source": "Zhang, Zhou & Sun, J. Fluid Mech. 814 (2017) 165-184, table 1",
     "method": "fourth-order compact finite differences, 257 x 257"},
    {"nusselt": 11.4, "source": "He, Fang, Gao, Huang & Bao, Chin. Phys. B 30 (2021) 094701, fig. 5(a)",
     "method": "second-order finite differences, read from the figure"},
]  # fmt: skip
DURATION = 600.0  # t_ff, the longest a run may go on
WINDOW = 100.0  # t_ff, the window that must be steady and is averaged over
OUTPUTS = 120  # a checkpoint every 5 t_ff (as 200 t_ff / 40: the interval of earlier runs, which go on)
STEADY_TOLERANCE = 0.02  # the window's halves, issue 22 (rbcsph.run.steady's default)


def box_run(resolution, root):
    overrides = {"fluid.rayleigh": RAYLEIGH, "fluid.prandtl": PRANDTL, "resolution.particles_per_height": resolution,
                 "output.diagnostics_every": 100, **ONE_ROLL}  # fmt: skip
    return common.convection_run(f"Ra1e7_N{resolution}", CASE, overrides, DURATION, root / "box_ra1e7", OUTPUTS,
                                 steady_window_ff=WINDOW)  # fmt: skip


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0])
    p.add_argument("--resolutions", type=int, nargs="+", default=[96, 128])
    args = p.parse_args(argv)
    runs = [box_run(n, args.runs) for n in args.resolutions]
    started = time.perf_counter()
    common.execute_all(runs, args.workers, threads=args.threads, pack=args.carry)
    rows = []
    for n, run in zip(args.resolutions, runs):  # each resolution its own part: each is hours of work
        row = common.nusselt_statistics(run, WINDOW, STEADY_TOLERANCE)
        row.update(rayleigh=RAYLEIGH, reference=REFERENCE)
        rows.append(row)
        text = common.nusselt_table([row])
        print(text)
        common.write_results(args.results / "box_ra1e7.json", {
            "study": "box_ra1e7", "aspect_ratio": 1.0, "prandtl": PRANDTL, "rayleigh": RAYLEIGH,
            "references": REFERENCE_SOURCES, "duration_free_fall_times": DURATION, "window_free_fall_times": WINDOW,
            "steady_tolerance": STEADY_TOLERANCE, "runs": [row], "table": text,
            "study_wall_seconds": time.perf_counter() - started,
        }, part=f"N{n}")  # fmt: skip
        if not args.no_figures:
            common.nusselt_series_figure([run], common.FIGURES / f"validation_box_ra1e7_N{n}.png",
                                         f"Square box, Ra = 1e7, Pr = 0.7, L/dr = {n}", {run.name: REFERENCE})  # fmt: skip
    return rows


if __name__ == "__main__":
    main()
