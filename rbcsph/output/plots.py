"""Time series and profile figures of a run with matplotlib (Agg, no pyplot).

``plot_run(out_dir)`` reads ``diagnostics.csv``, ``run.json`` and
the last particle frame and writes, into ``out_dir``:

* ``nusselt.png``: Nu at the bottom and top plates and the volume Nu against time;
* ``kinetic_energy.png``: the fluid's kinetic energy against time, log scale;
* ``temperature_profile.png``: the horizontally averaged temperature against
  height in the last frame, with the conduction profile T_hot - dT z/L dashed.

Figures are :class:`matplotlib.figure.Figure` objects drawn on their own Agg
canvas, so nothing touches pyplot's global state or the global rcParams.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from rbcsph.errors import UserError
from rbcsph.output.files import DIAGNOSTICS, atomic_write_bytes, read_diagnostics

STYLE = {
    "font.size": 11,
    "axes.labelsize": 12,
    "axes.titlesize": 12,
    "legend.fontsize": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "lines.linewidth": 1.8,
}
COLOURS = {"bottom": "#b40426", "top": "#3b4cc0", "volume": "0.2"}  # coolwarm's ends: hot / cold plate


def _figure(size=(6.4, 4.0)):
    from matplotlib.figure import Figure

    figure = Figure(figsize=size, layout="constrained")
    return figure, figure.add_subplot()


def _save(figure, path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(figure)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=200)
    atomic_write_bytes(path, buffer.getvalue())
    return path


def _time_axis(ax, t) -> None:
    """The run's time span as the x range; a single diagnostics row has none to span."""
    if t[-1] > t[0]:
        ax.set_xlim(t[0], t[-1])


def plot_nusselt(series: dict, path) -> Path:
    figure, ax = _figure()
    t = series["time"]
    ax.plot(t, series["nusselt_bottom"], color=COLOURS["bottom"], label="bottom plate (hot)")
    ax.plot(t, series["nusselt_top"], color=COLOURS["top"], label="top plate (cold)")
    ax.plot(t, series["nusselt_volume"], color=COLOURS["volume"], linestyle="-.", label="volume")
    ax.axhline(1.0, color="0.5", linewidth=0.8, linestyle=":", label="conduction, Nu = 1")
    ax.set(xlabel="time t [s]", ylabel="Nusselt number Nu [–]", title="Heat transport")
    _time_axis(ax, t)
    ax.legend(loc="best", frameon=False)
    return _save(figure, Path(path))


def plot_kinetic_energy(series: dict, path, dim: int) -> Path:
    figure, ax = _figure()
    t, energy = series["time"], series["kinetic_energy"]
    positive = energy > 0  # the fluid starts at rest: E = 0 cannot go on a log axis
    ax.semilogy(t[positive], energy[positive], color="0.15")
    unit = "J/m" if dim == 2 else "J"  # 2-D masses are per metre of depth
    ax.set(xlabel="time t [s]", ylabel=f"kinetic energy [{unit}]", title="Kinetic energy of the fluid")
    _time_axis(ax, t)
    return _save(figure, Path(path))


def plot_temperature_profile(frame, path, t_hot: float, t_cold: float, height: float, dim: int, bins: int) -> Path:
    data = frame.load()
    z = data["points"][:, dim - 1]  # the height axis: VTK y in 2-D, z in 3-D (rbcsph.output.vtu)
    from rbcsph.run.diagnostics import slab_means  # (imports taichi: only when a profile is drawn)

    centres, mean = slab_means(z, data["temperature"], height, bins)
    figure, ax = _figure((4.8, 4.8))
    fraction = np.linspace(0.0, 1.0, 2)
    ax.plot(t_hot - (t_hot - t_cold) * fraction, fraction, color="0.45", linestyle="--", label="conduction")
    ax.plot(mean, centres / height, color=COLOURS["bottom"], marker="o", markersize=3.5, label="simulation")
    ax.set(xlabel="horizontally averaged temperature ⟨T⟩ [K]", ylabel="height z / L [–]", ylim=(0.0, 1.0),
           title=f"Temperature profile at t = {frame.time:.4g} s")  # fmt: skip
    millimetres = height * 1e3
    right = ax.secondary_yaxis("right", functions=(lambda f: f * millimetres, lambda z: z / millimetres))
    right.set_ylabel("height z [mm]")
    ax.legend(loc="upper right", frameon=False)
    return _save(figure, Path(path))


def plot_run(out_dir) -> list[Path]:
    """Write ``nusselt.png``, ``kinetic_energy.png`` and ``temperature_profile.png`` into ``out_dir``.

    A figure whose input is missing (no diagnostics rows, no particle frame)
    is skipped; the written paths are returned. A run with neither to plot, or a
    damaged input, raises a UserError naming the file.
    """
    import matplotlib

    from rbcsph.output.vtu import read_frames
    from rbcsph.run.description import RunDescription

    out_dir = Path(out_dir)
    d = RunDescription.read(out_dir)
    series = read_diagnostics(out_dir / DIAGNOSTICS) if (out_dir / DIAGNOSTICS).exists() else {}
    frames = read_frames(out_dir)
    if not (series and len(series["time"]) > 0) and not frames:
        raise UserError(f"{out_dir}: nothing to plot (no diagnostics rows, no particle frames)")
    written = []
    with matplotlib.rc_context(STYLE):  # restored on exit: no global style change
        if series and len(series["time"]) > 0:
            written.append(plot_nusselt(series, out_dir / "nusselt.png"))
            written.append(plot_kinetic_energy(series, out_dir / "kinetic_energy.png", d.dim))
        if frames:
            bins = max(4, min(d.particles_per_height, 64))
            written.append(plot_temperature_profile(frames[-1], out_dir / "temperature_profile.png", d.t_hot,
                                                    d.t_cold, d.height, d.dim, bins))  # fmt: skip
    return written
