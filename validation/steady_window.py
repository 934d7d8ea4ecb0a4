"""How long a window the steady test needs: the Ra = 1e6 square box run for 200 t_ff (issue 22).

The seeded one-roll box of square_box.py, run without the steady stop to 200 t_ff. For
each window W and tolerance, the rbcsph.run.steady test (the halves of the last W agree
in both plates' Nu, the volume Nu and Re) is applied after every diagnostics row as a run
would apply it: the first row where it holds (the time and steps a run with
run.steady_window = W would have taken) and the plates' Nu there; and, over every later
row, the range of the plates' Nu over its window (how far a window of that length moves
once the flow is stationary). This is what chooses square_box.py's 20 t_ff window.

    python validation/steady_window.py [--workers 1]
"""

from __future__ import annotations

import time

import numpy as np

import common
from square_box import REFERENCE, box_run

RAYLEIGH = 1.0e6
RESOLUTION = 48
DURATION = 200.0  # t_ff
OUTPUTS = 25  # a frame and a checkpoint every 8 t_ff
WINDOWS = (15.0, 20.0, 30.0, 40.0)  # t_ff
TOLERANCES = (0.01, 0.02)


def long_run(root) -> common.CaseRun:
    base = box_run(RAYLEIGH, RESOLUTION, root, DURATION)
    t_ff = common.free_fall_time(base.case, common.physical_overrides(base.overrides))
    name = f"{base.name}_long"
    overrides = {**base.overrides, "output.interval": DURATION * t_ff / OUTPUTS}
    return common.CaseRun(name, base.case, overrides, root / "steady_window" / name)


def first_steady(series, time_ff, window_ff, tolerance):
    """(index, changes) of the first row where the last ``window_ff`` is steady, or None."""
    from rbcsph.run.steady import SteadyWatch

    watch = SteadyWatch(window_ff, tolerance)
    for i in range(time_ff.size):
        if watch.add({"time": time_ff[i], **{n: series[n][i] for n in ("nusselt_bottom", "nusselt_top",
                                                                        "nusselt_volume", "reynolds")}}):
            return i, watch.steady
    return None


def window_means(plates, time_ff, window_ff):
    """The plates' Nu averaged over [t - W, t] for every row t >= W (prefix sums)."""
    sums = np.concatenate([[0.0], np.cumsum(plates)])
    ends = np.arange(time_ff.size)[time_ff >= window_ff]
    starts = np.searchsorted(time_ff, time_ff[ends] - window_ff)
    return time_ff[ends], (sums[ends + 1] - sums[starts]) / (ends + 1 - starts)


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0])
    args = p.parse_args(argv)
    run = long_run(args.runs)
    started = time.perf_counter()
    common.execute_all([run], args.workers, threads=args.threads, pack=args.carry)
    summary = run.summary() or {}
    if summary.get("status") != "completed":
        print(f"{run.name}: {summary.get('status', 'missing')}")
        return None
    series = run.diagnostics()
    t_ff = common.free_fall_time(run.case, common.physical_overrides(run.overrides))
    time_ff = series["time"] / t_ff
    plates = 0.5 * (series["nusselt_bottom"] + series["nusselt_top"])
    reference = REFERENCE[RAYLEIGH]
    rows = []
    for window_ff in WINDOWS:
        for tolerance in TOLERANCES:
            row = {"window_free_fall_times": window_ff, "tolerance": tolerance}
            found = first_steady(series, time_ff, window_ff, tolerance)
            if found is not None:
                i, changes = found
                in_window = time_ff >= time_ff[i] - window_ff
                in_window &= time_ff <= time_ff[i]
                row.update(steady_at_free_fall_times=float(time_ff[i]), steps=int(series["step"][i]),
                           nusselt_plates=float(plates[in_window].mean()),
                           error=float(plates[in_window].mean() / reference - 1.0), halves_changes=changes)  # fmt: skip
                ends, means = window_means(plates, time_ff, window_ff)
                later = ends >= time_ff[i]
                row["later_windows_error_range"] = [float(means[later].min() / reference - 1.0),
                                                    float(means[later].max() / reference - 1.0)]  # fmt: skip
            rows.append(row)
    lines = ["| window (t_ff) | tolerance | steady at (t_ff) | steps | Nu plates there | error | later windows' error range |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        if "steps" not in r:
            lines.append(f"| {r['window_free_fall_times']:g} | {100 * r['tolerance']:g} % | not by {DURATION:g} | | | | |")
            continue
        low, high = r["later_windows_error_range"]
        lines.append(f"| {r['window_free_fall_times']:g} | {100 * r['tolerance']:g} % | {r['steady_at_free_fall_times']:.1f} | "
                     f"{r['steps']:,} | {r['nusselt_plates']:.3f} | {100 * r['error']:+.1f} % | "
                     f"{100 * low:+.1f} … {100 * high:+.1f} % |")  # fmt: skip
    text = "\n".join(lines)
    print(text)
    row = common.nusselt_statistics(run, 100.0)  # the last 100 t_ff, for the record
    common.write_results(args.results / "steady_window.json", {
        "study": "steady_window", "rayleigh": RAYLEIGH, "prandtl": 0.71, "particles_per_height": RESOLUTION,
        "reference": reference, "duration_free_fall_times": DURATION, "windows": rows, "table": text,
        "last_100_free_fall_times": row, "study_wall_seconds": time.perf_counter() - started,
    })  # fmt: skip
    return rows


if __name__ == "__main__":
    main()
