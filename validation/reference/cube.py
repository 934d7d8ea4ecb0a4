"""3-D reference: steady Nusselt numbers and onset of convection in a closed cube.

Boussinesq Rayleigh-Benard convection in a cube of side L (hot bottom T = 1, cold
top T = 0, adiabatic side walls, no slip everywhere) with the staggered-grid solver
validation/reference/box3d.py, at Ra = 1e4, Pr = 0.71. Free-fall units throughout
(lengths in L, times in L / sqrt(g alpha dT L)); growth rates in those units.
Writes validation/results/reference_cube.json.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python -m validation.reference.cube [--quick]

For each roll pattern the coarsest grid is time stepped from its seed, then every
grid is converged by Newton-Krylov from the previous grid's state, and the
Nusselt numbers are Richardson-extrapolated in h. Stability: leading eigenvalues
of the linearised step, and a long time integration from the steady state plus
random noise. Onset: the zero of the growth rate of the linearised step, by
linear interpolation between two Ra and then by secant steps to the grid's own
root. The same code in 2-D is checked against the Chebyshev square-box
references (validation/results/reference.json).
"""

from __future__ import annotations

import argparse
import datetime
import json
import subprocess
import sys
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the package importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import numpy as np  # noqa: E402
import scipy.optimize  # noqa: E402

from validation.reference import box3d  # noqa: E402
from validation.reference.box3d import Box  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "validation" / "results" / "reference_cube.json"
RA, PR = 1e4, 0.71
LITERATURE = {"cube_ra_c": 3389.0, "square_nu": {"10000": 2.1581, "100000": 3.91}, "square_ra_c": 2585.02}
FULL = {"grids": (16, 24, 32, 48, 64, 96), "stability_grids": (16, 24, 32, 48), "long_grid": 32,
        "long_time": 500.0, "onset_grids": (16, 24, 32, 48, 64), "onset_ra": (3200.0, 3600.0),
        "square": {1e4: (16, 24, 32, 48, 64, 96), 1e5: (32, 48, 64, 96)}, "square_onset_grids": (24, 48, 96)}
QUICK = {"grids": (12, 16, 24), "stability_grids": (12, 16), "long_grid": 12, "long_time": 300.0,
         "onset_grids": (12, 16), "onset_ra": (3200.0, 3600.0),
         "square": {1e4: (16, 24, 32)}, "square_onset_grids": (24, 48)}


def log(msg: str) -> None:
    print(msg, flush=True)


def seed(box: Box, pattern: str, amplitude: float = 0.1) -> box3d.State:
    """theta = amplitude * (pattern in x, y) * sin(pi z); 'x' gives cos(pi x), 'diag' cos(pi x) + cos(pi y)."""
    s = box3d.zero_state(box)
    centres = [(np.arange(m) + 0.5) / m for m in box.n]
    grids = np.meshgrid(*centres, indexing="ij")
    horiz = {"x": np.cos(np.pi * grids[0]),
             "diag": np.cos(np.pi * grids[0]) + (np.cos(np.pi * grids[1]) if box.dim == 3 else 0.0)}[pattern]
    s.theta = amplitude * horiz * np.sin(np.pi * grids[-1])
    return s


def orientation(box: Box, s: box3d.State) -> dict:
    """Roll axis from the angular momentum about the centre, sum (r - c) x u dV.

    Angle of its horizontal part from the x axis, in [0, 180) degrees: 90 for a roll
    whose axis is parallel to the y walls, 45 or 135 for a diagonal roll.
    """
    centres = np.meshgrid(*[(np.arange(m) + 0.5) / m - 0.5 for m in box.n], indexing="ij")
    u = [box3d._avg(box3d._pad(s.u[a], box.u_kinds(a), only=(a,)), a) for a in range(box.dim)]
    if box.dim == 2:
        return {"angular_momentum": float(np.mean(centres[1] * u[0] - centres[0] * u[1]))}
    x, y, z = centres
    lm = np.array([np.mean(y * u[2] - z * u[1]), np.mean(z * u[0] - x * u[2]), np.mean(x * u[1] - y * u[0])])
    angle = float(np.degrees(np.arctan2(lm[1], lm[0])) % 180.0)
    near = lambda a: min(abs(angle - a), 180 - abs(angle - a))  # noqa: E731
    kind = "side-parallel" if min(near(0), near(90)) < 2 else "diagonal" if min(near(45), near(135)) < 2 else "other"
    return {"angular_momentum": lm.tolist(), "axis_angle_deg": angle, "roll": kind,
            "vertical_fraction": float(abs(lm[2]) / np.linalg.norm(lm))}


def converge(box: Box, s: box3d.State, spin_up: float = 0.0) -> tuple[box3d.State, dict]:
    """Time step for spin_up (from a seed), then Newton-Krylov to the steady state."""
    t0 = time.time()
    if spin_up > 0:
        s, _ = box3d.integrate(box, s, spin_up)
    s, info = box3d.newton(box, s)
    return s, {**info, "seconds": time.time() - t0}


def branch(dim: int, ra: float, pattern: str, grids) -> tuple[list, dict]:
    """A roll state on every grid, coarse to fine; rows for the JSON and the states."""
    rows, states, prev = [], {}, None
    for n in grids:
        box = Box((n,) * dim, ra, PR)
        if prev is None:
            s, info = converge(box, seed(box, pattern), spin_up=30.0)
        else:
            s, info = converge(box, box3d.resample(prev[0], prev[1], box))
        nu = box3d.nusselt(box, s)
        rows.append({"n": n, "nu_bottom": nu["bottom"], "nu_top": nu["top"], "nu_volume": nu["volume"],
                     "max_w": float(np.abs(s.u[-1]).max()), **orientation(box, s), **info})
        log(f"  {dim}-D {pattern:4s} Ra {ra:g} n {n:3d}  Nu {nu['bottom']:.7f} {nu['top']:.7f} {nu['volume']:.7f}"
            f"  residual {info['residual']:.1e}  {info['seconds']:.1f} s")
        states[n], prev = s, (box, s)
    return rows, states


def richardson(ns, values) -> dict:
    """Extrapolation in h = 1/n from the three finest values, with the observed order.

    error: the larger of the shifts to the order-2 extrapolation of the finest pair
    and to the observed-order extrapolation of the three next-finest values.
    """
    def fit(n3, f3):
        h, f = 1.0 / np.asarray(n3, float), np.asarray(f3, float)
        ratio = (f[0] - f[1]) / (f[1] - f[2])
        g = lambda p: (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - ratio  # noqa: E731
        if not g(0.5) * g(6.0) < 0:
            return None, None
        p = scipy.optimize.brentq(g, 0.5, 6.0)
        return p, f[2] - (f[1] - f[2]) / ((h[1] / h[2]) ** p - 1.0)

    p, value = fit(ns[-3:], values[-3:])
    second = values[-1] - (values[-2] - values[-1]) / ((ns[-1] / ns[-2]) ** 2 - 1.0)
    out = {"grids": list(ns[-3:]), "order": p, "value": value, "order2_finest_pair": second}
    if value is None:
        return out
    shifts = [abs(value - second)]
    if len(ns) >= 4:
        p_prev, v_prev = fit(ns[-4:-1], values[-4:-1])
        if v_prev is not None:
            out.update(order_previous_triple=p_prev, value_previous_triple=v_prev)
            shifts.append(abs(value - v_prev))
    out["error"] = float(max(shifts))
    return out


def stability(box: Box, s: box3d.State) -> dict:
    """Leading growth rates about a steady state over 2 time units of steps a time run would take."""
    t0 = time.time()
    dt = box3d.cfl_dt(box, s)
    steps = int(np.ceil(2.0 / dt))
    sigma = box3d.leading_growth(box, s, dt=dt, steps=steps, k=6)
    return {"n": box.n[0], "dt": dt, "steps": steps, "leading_growth_rates": sigma.tolist(),
            "stable": bool(sigma[0] < 0), "seconds": time.time() - t0}


def long_run(box: Box, s: box3d.State, t_end: float, noise: float = 1e-3) -> dict:
    """Integrate the steady state plus random theta noise; did it stay?"""
    t0 = time.time()
    start = box3d.State(list(s.u), s.theta + noise * np.random.default_rng(1).normal(size=s.theta.shape), s.p)
    end, info = box3d.integrate(box, start, t_end, tol=1e-10)
    nu0, nu1 = box3d.nusselt(box, s)["bottom"], box3d.nusselt(box, end)["bottom"]
    o0, o1 = orientation(box, s), orientation(box, end)
    stayed = abs(nu1 - nu0) < 1e-5 and abs(o1["axis_angle_deg"] - o0["axis_angle_deg"]) < 1.0
    return {"n": box.n[0], "noise": noise, "time": info["time"], "final_rate": info["rate"], "nu_start": nu0,
            "nu_end": nu1, "orientation_end": o1, "stayed": bool(stayed),
            "nu_history": info["history"][:: max(1, len(info["history"]) // 40)], "seconds": time.time() - t0}


def onset(dim: int, grids, ras) -> dict:
    """Ra_c per grid: growth rates at two Ra, their linear zero, then secant steps to the root."""
    out = {}
    for n in grids:
        t0 = time.time()
        sig = lambda ra: float(box3d.leading_growth(Box((n,) * dim, ra, PR), dt=0.5, steps=4, k=4)[0])  # noqa: E731
        pts = [(ra, sig(ra)) for ra in ras]
        linear = pts[0][0] - pts[0][1] * (pts[1][0] - pts[0][0]) / (pts[1][1] - pts[0][1])
        a, b = pts
        root, last = linear, np.inf
        for _ in range(5):
            c = (root, sig(root))
            last = c[1]
            if abs(last) < 1e-9:
                break
            a, b = b, c
            root = b[0] - b[1] * (b[0] - a[0]) / (b[1] - a[1])
        out[str(n)] = {"growth_rates": [[r, g] for r, g in pts], "ra_c_linear": linear, "ra_c": root,
                       "growth_rate_at_last_secant_point": last, "seconds": time.time() - t0}
        log(f"  onset {dim}-D n {n}: sigma {[round(g, 6) for _, g in pts]}  Ra_c linear {linear:.2f}  root {root:.2f}")
    ns = [int(k) for k in out]
    if len(ns) >= 3:
        out["richardson"] = richardson(ns, [out[str(k)]["ra_c"] for k in ns])
    return out


def square_check(cfg: dict) -> dict:
    """The same solver in 2-D: the square box (adiabatic sides) against the Chebyshev values."""
    out = {}
    for ra, grids in cfg["square"].items():
        rows, _ = branch(2, ra, "x", grids)
        ns, nus = [r["n"] for r in rows], [r["nu_bottom"] for r in rows]
        out[f"Ra{ra:g}"] = {"rows": rows, "richardson": richardson(ns, nus) if len(ns) >= 3 else None,
                            "chebyshev": LITERATURE["square_nu"][str(int(ra))]}
    out["onset"] = onset(2, cfg["square_onset_grids"], (2500.0, 2700.0))
    return out


def git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    except OSError:
        return "unknown"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="coarse grids only")
    parser.add_argument("--output", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    cfg = QUICK if args.quick else FULL
    t0 = time.time()
    result = {"description": __doc__.split("\n\n")[0], "units": "free-fall: L, L / sqrt(g alpha dT L), dT",
              "command": "python -m validation.reference.cube" + (" --quick" if args.quick else ""),
              "git_commit": git("rev-parse", "HEAD"),
              "uncommitted": git("status", "--porcelain", "validation/reference").splitlines(),
              "date": datetime.datetime.now().isoformat(timespec="seconds"),
              "ra": RA, "pr": PR, "literature": LITERATURE, "config": {k: str(v) for k, v in cfg.items()}}
    result["square_check"] = square_check(cfg)
    result["states"] = {}
    for pattern, name in (("x", "side_parallel_seed"), ("diag", "diagonal_seed")):
        rows, states = branch(3, RA, pattern, cfg["grids"])
        ns = [r["n"] for r in rows]
        entry = {"seed": "theta ~ " + ("cos(pi x)" if pattern == "x" else "cos(pi x) + cos(pi y)") + " sin(pi z)",
                 "rows": rows, "richardson": {k: richardson(ns, [r[k] for r in rows])
                                              for k in ("nu_bottom", "nu_top", "nu_volume")},
                 "stability": [stability(Box((n,) * 3, RA, PR), states[n]) for n in cfg["stability_grids"]]}
        for st in entry["stability"]:
            log(f"  {name} n {st['n']}: growth rates {np.round(st['leading_growth_rates'][:3], 5).tolist()}")
        n = cfg["long_grid"]
        entry["long_run"] = long_run(Box((n,) * 3, RA, PR), states[n], cfg["long_time"])
        lr = entry["long_run"]
        log(f"  {name} long run n {n}: Nu {lr['nu_start']:.6f} -> {lr['nu_end']:.6f} at t {lr['time']:.0f},"
            f" roll {lr['orientation_end']['roll']} ({lr['orientation_end']['axis_angle_deg']:.1f} deg)")
        result["states"][name] = entry
    result["onset"] = onset(3, cfg["onset_grids"], cfg["onset_ra"])
    result["seconds"] = time.time() - t0
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(result, indent=1) + "\n")
    log(f"wrote {args.output} after {result['seconds']:.0f} s")


if __name__ == "__main__":
    main()
