"""Study 5 of the validation: Nu against resolution and smoothing ratio (issue 5).

Ra = 1e4 in the periodic cell of heat_transport.py (reference Nu = 2.652).
Resolutions L/dr = 16, 24, 32 at the default h/dr (2.2) give the observed order
from a least-squares fit of log|Nu - 2.652| against log(L/dr); h/dr = 1.7, 2.0
and 2.4 at L/dr = 24 show the smoothing-ratio dependence, which at fixed h/dr
does not shrink with dr (the particle-noise error, docs/validation.md §5).

    python validation/convergence.py [--quick]
"""

from __future__ import annotations

import time

import common
import heat_transport
import numpy as np

RAYLEIGH = 1.0e4
REFERENCE = 2.652
RESOLUTIONS = (16, 24, 32)
SMOOTHING = (1.7, 2.0, 2.4)


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0])
    p.add_argument("--smoothing", type=float, nargs="*", default=list(SMOOTHING), help="h/dr values tried at L/dr = 24")
    args = p.parse_args(argv)
    resolutions = (16, 24) if args.quick else RESOLUTIONS
    smoothing = () if args.quick else tuple(args.smoothing)
    length = None  # the study's own run length: the quick version shares its first two runs
    runs = [heat_transport.periodic_run(RAYLEIGH, n, args.runs, duration_ff=length) for n in resolutions]
    runs += [heat_transport.periodic_run(RAYLEIGH, 24, args.runs, ratio, duration_ff=length) for ratio in smoothing]
    started = time.perf_counter()
    common.execute_all(runs, args.workers, threads=args.threads, pack=args.carry)
    rows = common.reference_rows(runs, [RAYLEIGH] * len(runs), [REFERENCE] * len(runs), heat_transport.WINDOW)
    done = [r for r in rows if r["status"] == "completed" and r["smoothing_ratio"] == common.SMOOTHING_RATIO]
    order = {}
    for estimator in ("nusselt_plates", "nusselt_volume"):
        errors = np.array([abs(r[estimator] - REFERENCE) for r in done])
        n = np.array([r["particles_per_height"] for r in done], dtype=float)
        if len(done) >= 2 and np.all(errors > 0):
            order[estimator] = float(-np.polyfit(np.log(n), np.log(errors), 1)[0])
    text = common.nusselt_table(rows)
    print(text)
    print("observed order:", order)
    common.write_results(args.results / ("convergence_quick.json" if args.quick else "convergence.json"), {
        "study": "convergence", "quick": args.quick, "rayleigh": RAYLEIGH, "reference": REFERENCE,
        "runs": rows, "observed_order": order, "table": text, "study_wall_seconds": time.perf_counter() - started,
    })  # fmt: skip
    if not args.no_figures and not args.quick:
        figure(done, order, common.FIGURES / "validation_convergence.png")
    return rows, order


def figure(rows, order, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.6, 4.2))
    n = [r["particles_per_height"] for r in rows]
    for key, label in (("nusselt_plates", "plates"), ("nusselt_volume", "volume")):
        ax.loglog(n, [abs(r[key] - REFERENCE) / REFERENCE for r in rows], "o-",
                  label=f"{label} (order {order.get(key, float('nan')):.2f})")
    ax.set_xlabel("L / dr")
    ax.set_ylabel("|Nu - 2.652| / 2.652")
    ax.set_title(f"Ra = 1e4, periodic, h/dr = {common.SMOOTHING_RATIO:g}")
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
