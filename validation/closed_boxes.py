"""Convection in closed boxes of aspect ratio 2 and 4 against the roll state each run reaches.

Ra = 1e4, Pr = 0.71, adiabatic no-slip side walls, L/dr 24, from random noise
(1e-2 dT) for 80 free-fall times; Nu averaged over the last 15 t_ff. A box of
Gamma = 2 or 4 has several stable steady states, one per number of rolls, with
different Nusselt numbers (validation/results/reference.json lists those the
reference solver's continuation from the linear modes reaches): each run is
compared with the steady state of the pattern it reached, the one that Newton's
method converges to from the run's final state (validation/reference/from_particles.py),
on two collocation grids; rolls are counted from the sign changes of the
mid-height vertical velocity.

    python validation/closed_boxes.py [--quick]
"""

from __future__ import annotations

import time

import common
import numpy as np

CASE = common.CASES / "rbc_ra1e6_box.toml"
ASPECT_RATIOS = (2.0, 4.0)
RAYLEIGH = 1.0e4
DURATION, WINDOW = 80.0, 15.0


def box_run(aspect_ratio: float, resolution: int, root, duration_ff: float):
    overrides = {"fluid.rayleigh": RAYLEIGH, "cell.aspect_ratio": aspect_ratio,
                 "resolution.particles_per_height": resolution, "output.diagnostics_every": 20}  # fmt: skip
    return common.convection_run(f"G{aspect_ratio:g}_Ra{RAYLEIGH:g}_N{resolution}", CASE, overrides, duration_ff,
                                 root / "closed_boxes")  # fmt: skip


def roll_count(position: np.ndarray, velocity: np.ndarray, height: float, width: float) -> int:
    """Rolls across the box: sign changes of the mean vertical velocity of the middle half
    of the height, in columns a quarter of the height wide, ignoring columns slower than
    10 % of the fastest."""
    middle = np.abs(position[:, -1] - 0.5 * height) < 0.25 * height
    columns = max(4, int(round(4.0 * width / height)))
    which = np.clip((position[middle, 0] / width * columns).astype(int), 0, columns - 1)
    sums = np.bincount(which, weights=velocity[middle, -1], minlength=columns)
    counts = np.maximum(np.bincount(which, minlength=columns), 1)
    mean = sums / counts
    signs = np.sign(mean[np.abs(mean) > 0.1 * np.abs(mean).max()])
    return int(np.count_nonzero(np.diff(signs) != 0))


def final_rolls(run) -> int:
    state = np.load(run.out / "checkpoint.npz")
    fluid = state["kind"] == 0
    height = float(run.overrides.get("cell.height", 0.01))
    width = float(run.overrides["cell.aspect_ratio"]) * height
    return roll_count(state["position"][fluid], state["velocity"][fluid], height, width)


#: Collocation grids (nx, nz) of the nearest steady state: the reported one and a coarser check.
REFERENCE_GRIDS = {2.0: ((56, 28), (40, 20)), 4.0: ((80, 28), (64, 20))}


def nearest_steady_state(run, aspect_ratio: float, grids=None) -> dict:
    """Nu, rolls and linear stability of the steady state nearest to the run's final state,
    on the grids (fine, coarse) (default: REFERENCE_GRIDS of the aspect ratio): Newton's
    method from the particles on the coarse grid, then that state refined onto the fine
    grid, so that both grids hold the same branch (two solves from the particles can land
    on two different steady states of the same roll count)."""
    from rbcsph.config.case import load_case
    from rbcsph.build.fluid import build_fluid
    from rbcsph.config.runtime import current_settings, init_taichi
    from validation.reference import from_particles, grid, steady

    if current_settings() is None:  # tabulated fluids (helium) build Taichi tables
        init_taichi("cpu", "f64", threads=1)
    case = load_case(run.out / "case.resolved.toml")
    fluid = build_fluid(case)
    state = np.load(run.out / "checkpoint.npz")
    particles = [state[name][state["kind"] == 0] for name in ("position", "velocity", "temperature")]
    physics = dict(height=case.cell.height, diffusivity=fluid.diffusivity, t_hot=case.plates.t_hot,
                   t_cold=case.plates.t_cold, rayleigh=fluid.rayleigh, prandtl=fluid.prandtl)  # fmt: skip
    result, steady_state = {}, None
    fine, coarse = grids or REFERENCE_GRIDS[aspect_ratio]
    for label, (nx, nz) in (("coarse", coarse), ("fine", fine)):
        layout = grid.box(aspect_ratio, nx, nz)
        if steady_state is None:
            steady_state = from_particles.nearest_steady_state(layout, *particles, **physics)
        else:
            steady_state = steady.refine(steady_state, layout)
        if not steady_state.converged:
            return {"converged": False, "grid": [nx, nz]}
        nu = steady.nusselt(steady_state)
        result[label] = {"grid": [nx, nz], "nusselt": nu["bottom"], "nusselt_volume": nu["volume"],
                         "rolls": steady.rolls(steady_state), "residual": steady_state.residual}  # fmt: skip
        if label == "fine":
            result["stable"] = bool(steady.stability(steady_state)["stable"])
    result["converged"] = True
    return result


def roll_state_reference(run, aspect_ratio: float) -> dict:
    """The rolls a completed run reached, the steady state nearest to its final state, and that
    state's Nu as the run's reference where its roll count is the run's (else None)."""
    rolls = final_rolls(run)
    steady_state = nearest_steady_state(run, aspect_ratio)
    matches = steady_state["converged"] and steady_state["fine"]["rolls"] == rolls
    return {"rolls": rolls, "nearest_steady_state": steady_state,
            "reference": round(steady_state["fine"]["nusselt"], 4) if matches else None}  # fmt: skip


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0])
    p.add_argument("--resolution", type=int, default=24)
    args = p.parse_args(argv)
    resolution = 16 if args.quick else args.resolution
    runs = [box_run(gamma, resolution, args.runs, 40.0 if args.quick else DURATION) for gamma in ASPECT_RATIOS]
    started = time.perf_counter()
    common.execute_all(runs, args.workers, threads=args.threads, pack=args.carry)
    rows = []
    for gamma, run in zip(ASPECT_RATIOS, runs):
        row = common.nusselt_statistics(run, 10.0 if args.quick else WINDOW)
        if row["status"] == "completed":
            row.update(roll_state_reference(run, gamma))
        row.update(rayleigh=RAYLEIGH, aspect_ratio=gamma)
        rows.append(row)
    text = common.nusselt_table(rows)
    print(text)
    common.write_results(args.results / ("closed_boxes_quick.json" if args.quick else "closed_boxes.json"), {
        "study": "closed_boxes", "quick": args.quick, "prandtl": 0.71, "runs": rows, "table": text,
        "study_wall_seconds": time.perf_counter() - started}, part=None if args.quick else f"N{resolution}")  # fmt: skip
    if not args.no_figures and not args.quick:
        common.nusselt_series_figure(runs, common.FIGURES / f"validation_closed_boxes_N{resolution}.png",
                                     f"Closed boxes Gamma = 2, 4, Ra = 1e4, L/dr = {resolution}",
                                     {r.name: row.get("reference") for r, row in zip(runs, rows) if row.get("reference")})  # fmt: skip
    return rows


if __name__ == "__main__":
    main()
