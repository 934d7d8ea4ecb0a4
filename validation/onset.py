"""Study 2 of the validation: the onset of convection (issue 5).

A periodic layer one critical wavelength wide (2.0158 L, two rolls), rigid
isothermal plates, Boussinesq fluid (alpha dT = 0.05, Pr = 0.71), seeded with the
mode cos(k_c x) sin(pi z / L) of amplitude 1e-3 dT, k_c = 3.117 / L. For each
Ra the growth rate of the kinetic energy is fitted over a window after the
start-up transient, sigma = d ln|a| / dt of the projection a of v_z on the mode
(the temperature projection and (d ln E_kin / dt) / 2 are reported beside it),
and compared with the linear
theory of validation/linear_theory.py. A quadratic fit of sigma(Ra) gives Ra_c
(sigma = 0); theory 1707.76.

    python validation/onset.py [--quick] [--workers 2]
"""

from __future__ import annotations

import time

import common
import linear_theory
import numpy as np

CASE = common.CASES / "onset.toml"
ASPECT = 2.0158
PRANDTL = 0.71
RAYLEIGH = (1200.0, 1500.0, 1800.0, 2000.0, 2300.0, 2600.0)
RESOLUTIONS = (16, 24, 32)
DURATION = 30.0  # t_ff per run
# Fit window [t_ff]. From 6 t_ff on the faster modes of linear theory (>= 1.0 / t_ff
# here) have decayed by e^-6. After ~14 t_ff a second, slower component of the
# opposite sign takes over in the decaying runs (the rate of ln|a| steepens
# steadily, e.g. -0.030, -0.044, -0.062, -0.090 / t_ff in successive 4 t_ff at
# Ra = 1500, L/dr = 16, against -0.044 in theory; it is linear in the amplitude
# and absent without perturbation). Its rate is reported as sigma_late.
FIT_START, FIT_END = 6.0, 14.0
FRAMES = 60  # particle frames per run, for the mode projections


def runs(rayleighs, resolutions, duration, root):
    out = []
    for n in resolutions:
        for ra in rayleighs:
            overrides = {"fluid.rayleigh": ra, "resolution.particles_per_height": n, "cell.aspect_ratio": ASPECT}
            t_ff = common.free_fall_time(CASE, overrides)
            overrides |= {"run.t_end": duration * t_ff, "output.interval": duration * t_ff / FRAMES,
                          "output.diagnostics_every": 10, "output.checkpoint_every": FRAMES // 4,
                          "render.every": 0}  # fmt: skip
            out.append(common.CaseRun(f"N{n}_Ra{ra:g}", CASE, overrides, root / "onset" / f"N{n}_Ra{ra:g}"))
    return out


def growth_rate(time_ff, amplitude, start, end=None, power=1):
    """sigma (1/t_ff) from a least-squares line through ln(amplitude) on [start, end];
    power = 2 for an energy (it grows at 2 sigma)."""
    end = time_ff[-1] if end is None else end
    window = (time_ff >= start) & (time_ff <= end) & (amplitude > 0)
    slope, intercept = np.polyfit(time_ff[window], np.log(amplitude[window]), 1)
    residual = np.log(amplitude[window]) - (slope * time_ff[window] + intercept)
    return slope / power, float(np.sqrt(np.mean(residual**2)))


def mode_amplitudes(run, height, t_hot, t_cold):
    """|sum v_z e^{i k x} sin(pi z / L)| and the same of T - T_conduction(z), per frame.

    Projecting on the seeded roll (any horizontal phase) filters out the acoustic
    and lattice noise that sets a floor under the kinetic energy of a decaying mode.
    """
    from rbcsph.output.vtu import read_frames

    k = 3.117 / height
    times, velocity_mode, temperature_mode = [], [], []
    for frame in read_frames(run.out):
        data = frame.load()
        x, z = data["points"][:, 0], data["points"][:, 1]
        shape = np.exp(1j * k * x) * np.sin(np.pi * np.clip(z, 0.0, height) / height)
        conduction = t_hot - (t_hot - t_cold) * z / height
        times.append(frame.time)
        velocity_mode.append(abs(np.sum(data["velocity"][:, 1] * shape)) / len(x))
        temperature_mode.append(abs(np.sum((data["temperature"] - conduction) * shape)) / len(x))
    return np.array(times), np.array(velocity_mode), np.array(temperature_mode)


def critical_rayleigh(rayleighs, sigmas):
    """Root of a quadratic least-squares fit of sigma(Ra) (diffusive units) in the sampled range."""
    coefficients = np.polyfit(rayleighs, sigmas, 2 if len(rayleighs) >= 4 else 1)
    roots = [r.real for r in np.roots(coefficients) if abs(r.imag) < 1e-9 and 0.5 * min(rayleighs) < r.real < 2 * max(rayleighs)]
    return (min(roots, key=lambda r: abs(r - 1707.76)) if roots else float("nan")), coefficients.tolist()


def analyse(case_runs, duration):
    rows = []
    for run in case_runs:
        summary = run.summary() or {}
        if summary.get("status") != "completed":
            rows.append({"run": run.name, "status": summary.get("status", "missing")})
            continue
        series = run.diagnostics()
        ra = run.overrides["fluid.rayleigh"]
        t_ff = common.free_fall_time(CASE, common.physical_overrides(run.overrides))
        frame_time, velocity_mode, temperature_mode = mode_amplitudes(run, 0.01, 305.0, 295.0)
        time_ff = frame_time / t_ff
        end = min(FIT_END, duration)
        sigma_ff, scatter = growth_rate(time_ff, velocity_mode, FIT_START, end)
        sigma_temperature, _ = growth_rate(time_ff, temperature_mode, FIT_START, end)
        sigma_kinetic, _ = growth_rate(series["time"] / t_ff, series["kinetic_energy"], FIT_START, end, power=2)
        half = 0.5 * (FIT_START + end)
        early, _ = growth_rate(time_ff, velocity_mode, FIT_START, half)
        late, _ = growth_rate(time_ff, velocity_mode, half, end)
        after, _ = growth_rate(time_ff, velocity_mode, end) if duration > end + 4.0 else (float("nan"), None)
        scale = np.sqrt(ra * PRANDTL)  # L^2 / kappa in t_ff
        theory = linear_theory.growth_rate(ra, 3.117, PRANDTL)
        rows.append({
            "run": run.name,
            "status": "completed",
            "particles_per_height": run.overrides["resolution.particles_per_height"],
            "rayleigh": ra,
            "sigma_free_fall": sigma_ff,
            "sigma_diffusive": sigma_ff * scale,
            "sigma_diffusive_first_half": early * scale,
            "sigma_diffusive_second_half": late * scale,
            "sigma_diffusive_temperature_mode": sigma_temperature * scale,
            "sigma_diffusive_kinetic_energy": sigma_kinetic * scale,
            "sigma_diffusive_late": after * scale,
            "log_fit_rms": scatter,
            "sigma_theory_diffusive": theory,
            "fluid_particles": summary.get("fluid_particles"),
            "steps": summary.get("steps"),
            "wall_seconds": summary.get("wall_seconds"),
            "mach_max": summary.get("mach_max"),
            "escaped_max": summary.get("escaped_max"),
        })  # fmt: skip
    return rows


def figure(rows, path, resolutions):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    ra = np.linspace(1100, 2700, 200)
    ax.plot(ra, [linear_theory.growth_rate(r, 3.117, PRANDTL) for r in ra], "k-", lw=1.5, label="linear theory")
    for n in resolutions:
        sel = [r for r in rows if r.get("particles_per_height") == n]
        if sel:
            ax.plot([r["rayleigh"] for r in sel], [r["sigma_diffusive"] for r in sel], "o--", label=f"SPH, L/dr = {n}")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.axvline(1707.76, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("Ra")
    ax.set_ylabel(r"growth rate $\sigma$  [$\kappa/L^2$]")
    ax.set_title(r"Onset, rigid plates, $k_c L = 3.117$, Pr = 0.71")
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    print(f"wrote {path}")


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0])
    p.add_argument("--resolutions", type=int, nargs="+", default=list(RESOLUTIONS), help="particles per height")
    args = p.parse_args(argv)
    rayleighs = (1500.0, 2000.0, 2600.0) if args.quick else RAYLEIGH
    resolutions = (24,) if args.quick else tuple(args.resolutions)  # h/dr 2.2 is coarse at 16
    duration = 20.0 if args.quick else DURATION
    case_runs = runs(rayleighs, resolutions, duration, args.runs)
    started = time.perf_counter()
    common.execute_all(case_runs, args.workers, threads=args.threads, pack=args.carry)
    rows = analyse(case_runs, duration)
    per_resolution = {}
    for n in resolutions:
        sel = [r for r in rows if r.get("particles_per_height") == n and r["status"] == "completed"]
        if len(sel) >= 2:
            ra_c, coefficients = critical_rayleigh([r["rayleigh"] for r in sel], [r["sigma_diffusive"] for r in sel])
            per_resolution[str(n)] = {"critical_rayleigh": ra_c, "error": ra_c / 1707.76 - 1.0,
                                      "fit_coefficients": coefficients}  # fmt: skip
            print(f"L/dr = {n}: Ra_c = {ra_c:.1f} ({100 * (ra_c / 1707.76 - 1):+.2f} % vs 1707.76)")
    for r in rows:
        if r["status"] == "completed":
            print(f"  {r['run']:>14}: sigma = {r['sigma_diffusive']:+.3f} (halves {r['sigma_diffusive_first_half']:+.3f}"
                  f" / {r['sigma_diffusive_second_half']:+.3f}), theory {r['sigma_theory_diffusive']:+.3f} kappa/L^2")
    name = "onset_quick.json" if args.quick else "onset.json"
    common.write_results(args.results / name, {
        "study": "onset", "quick": args.quick, "theory_critical_rayleigh": linear_theory.critical_rayleigh(),
        "aspect_ratio": ASPECT, "prandtl": PRANDTL, "duration_free_fall_times": duration,
        "fit_window_free_fall_times": [FIT_START, FIT_END], "runs": rows, "critical": per_resolution,
        "study_wall_seconds": time.perf_counter() - started,
    })  # fmt: skip
    if not args.no_figures and not args.quick:
        figure(rows, common.FIGURES / "validation_onset.png", resolutions)
    return per_resolution


if __name__ == "__main__":
    main()
