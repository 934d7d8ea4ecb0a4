"""Off-screen PNG frames and movies of particle frames with pyvista.

Conventions: particle frames come from :mod:`rbcsph.output.vtu`, whose points are
VTK (x, y, 0) in 2-D (y = height) and (x, y, z) in 3-D (z = height). A 2-D
frame looks at the x-height plane with a parallel projection; a 3-D frame
shows the vertical mid-plane y = D/2 (particles within one spacing of it)
beside a perspective view of all fluid particles as shaded spheres.
Temperature uses a diverging map with the fixed range [T_cold, T_hot], speed
viridis with a range fixed for the whole run; hot (bottom) and cold (top)
plates are drawn in the temperature map's end colours.

``style="field"`` (default) draws the plane as the linear interpolation of
the particle values on their Delaunay triangulation, closed at the walls by
the boundary conditions (plate temperatures, adiabatic sides, no slip): a
continuous field. ``style="particles"`` draws flat discs of radius 0.7
spacing instead, which shows the particles themselves.

pyvista is imported inside the functions and no global theme is changed.
Whether off-screen rendering works is probed once per process in a subprocess
(a driver crash there cannot kill the caller): :func:`check_rendering`.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np

from rbcsph.output.files import atomic_write_bytes

FIELDS = {"temperature": ("coolwarm", "temperature [K]"), "velocity": ("viridis", "speed [m/s]")}
SPLAT = 0.7  # disc radius / particle spacing: covers a hexagonal or bcc lattice
_PROBE = ("import pyvista as pv\n"
          "p = pv.Plotter(off_screen=True, window_size=(32, 32))\n"
          "p.add_mesh(pv.Sphere())\n"
          "img = p.screenshot(return_img=True)\n"
          "p.close()\n"
          "assert img.std() > 0, 'the test image is blank'\n")  # fmt: skip
_probe_result: str | None = None  # None: not probed yet; "": works; else why not


class RenderError(RuntimeError):
    """Off-screen rendering (or movie encoding) is not possible here."""


def check_rendering(timeout: float = 180.0) -> None:
    """Raise :class:`RenderError` unless a tiny off-screen render works (probed once, in a subprocess)."""
    global _probe_result
    if _probe_result is None:
        if not os.environ.get("DISPLAY") and "VTK_DEFAULT_OPENGL_WINDOW" not in os.environ:
            # Headless: try EGL directly, which spares VTK's "bad X server" warning.
            egl = dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow")
            try:
                quiet = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                                       timeout=timeout, env=egl)  # fmt: skip
                if quiet.returncode == 0 and "WARN" not in quiet.stderr:
                    os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkEGLRenderWindow"
                    _probe_result = ""  # that was the probe: EGL works
            except (subprocess.TimeoutExpired, OSError):
                pass
    if _probe_result is None:
        try:
            done = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=timeout)
            lines = [line for line in done.stderr.splitlines() if line.strip()]
            if done.returncode == 0:
                _probe_result = ""
            elif done.returncode < 0:
                _probe_result = f"the test render died with signal {-done.returncode}"
            else:
                _probe_result = lines[-1] if lines else f"the test render exited with status {done.returncode}"
        except (subprocess.TimeoutExpired, OSError) as exc:
            _probe_result = f"the test render failed: {exc}"
    if _probe_result:
        raise RenderError(f"off-screen rendering unavailable: {_probe_result}")


def _colour(cmap: str, value: float) -> tuple:
    import matplotlib

    return tuple(float(c) for c in matplotlib.colormaps[cmap](value)[:3])


def _format_rayleigh(rayleigh) -> str:
    """"Ra = 2.5 × 10⁵" (plain below 10^4)."""
    if rayleigh is None or not math.isfinite(rayleigh) or rayleigh <= 0:
        return "Ra = n/a"
    rounded = float(f"{rayleigh:.3g}")  # 9.9999e4 -> 1e5, not "10 x 10^4"
    if rounded < 1e4:
        return f"Ra = {rayleigh:.0f}" if rayleigh >= 100 else f"Ra = {rayleigh:.3g}"
    exponent = math.floor(math.log10(rounded) + 1e-12)
    mantissa = f"{rounded / 10**exponent:.3g}"
    power = "10" + str(exponent).translate(str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹"))
    return f"Ra = {power}" if mantissa == "1" else f"Ra = {mantissa} × {power}"


def _tick_format(low: float, high: float) -> str:
    """printf format with just the decimals the five colour-bar ticks of [low, high] need."""
    step = (high - low) / 4
    for decimals in range(7):
        if step > 0 and all(abs(round(v, decimals) - v) <= 1e-9 * max(abs(v), step) for v in (low, step)):
            return f"%.{decimals}f"
    return "%.3g"


def nice_ceiling(value: float) -> float:
    """The smallest of 1, 1.2, 1.6, 2, 2.4, 3, 4, 5, 6, 8 (x 10^k) >= ``value``: round quarter ticks."""
    if not value > 0:
        return 1e-12
    scale = 10.0 ** math.floor(math.log10(value))
    return next(m * scale for m in (1, 1.2, 1.6, 2, 2.4, 3, 4, 5, 6, 8, 10) if m * scale >= value * (1 - 1e-12))


def _values(data: dict, field: str) -> np.ndarray:
    if field == "temperature":
        return np.asarray(data["temperature"], dtype=float)
    return np.asarray(data["speed"] if "speed" in data else np.linalg.norm(data["velocity"], axis=1), dtype=float)


def _embed(uv: np.ndarray, axes, level: float) -> np.ndarray:
    """Plane coordinates (horizontal, height) to 3-D points, ``level`` along the normal."""
    points = np.full((len(uv), 3), float(level))
    points[:, axes[0]], points[:, axes[1]] = uv[:, 0], uv[:, 1]
    return points


def _walls(uv, values, field, width, height, spacing, periodic, t_hot, t_cold):
    """Points on the walls carrying the boundary values that close the interpolated field."""
    along = np.linspace(0.0, width, max(2, math.ceil(2 * width / spacing)) + 1)
    points = [np.column_stack([along, np.zeros_like(along)]), np.column_stack([along, np.full_like(along, height)])]
    hot, cold = (t_hot, t_cold) if field == "temperature" else (0.0, 0.0)  # no slip: speed 0
    wall_values = [np.full_like(along, hot), np.full_like(along, cold)]
    if not periodic:
        up = np.linspace(0.0, height, max(2, math.ceil(2 * height / spacing)) + 1)[1:-1]
        for x in (0.0, width):
            side = np.column_stack([np.full_like(up, x), up])
            if field == "temperature" and len(uv):  # adiabatic: the nearest particle's temperature
                near = np.flatnonzero(np.abs(uv[:, 0] - x) < 2.0 * spacing)
                near = near if near.size else np.arange(len(uv))
                closest = np.argmin(np.abs(uv[near, None, 1] - up[None, :]) + np.abs(uv[near, None, 0] - x), axis=0)
                side_values = values[near][closest]
            else:
                side_values = np.zeros_like(up)
            points.append(side)
            wall_values.append(side_values)
    return np.concatenate(points), np.concatenate(wall_values)


def _surface(uv, values, spacing):
    """Delaunay triangulation of the plane points without triangles longer than 2.5 spacings (voids)."""
    import matplotlib.tri as mtri

    _, unique = np.unique(np.round(uv / (1e-6 * spacing)), axis=0, return_index=True)  # slab points may coincide
    uv, values = uv[unique], values[unique]
    triangles = mtri.Triangulation(uv[:, 0], uv[:, 1]).triangles
    corners = uv[triangles]
    longest = np.max(np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2), axis=1)
    triangles = triangles[longest < 2.5 * spacing]
    return uv, values, triangles


def _add_plane(plotter, uv, values, axes, level, cmap, clim, spacing, style, bar):
    import pyvista as pv

    common = dict(cmap=cmap, clim=clim, lighting=False, show_scalar_bar=bar is not None, scalar_bar_args=bar or {})
    if style == "field":
        uv, values, triangles = _surface(uv, values, spacing)
        mesh = pv.PolyData.from_regular_faces(_embed(uv, axes, level), triangles)
        mesh["value"] = values
        plotter.add_mesh(mesh, scalars="value", interpolate_before_map=True, **common)
    else:
        _splats(plotter, _embed(uv, axes, level), values, SPLAT * spacing, common)
    if bar is not None:  # tick labels below the bar, the title above it
        actor = plotter.scalar_bars[bar["title"]]
        actor.SetTextPositionToPrecedeScalarBar()
        for prop in (actor.GetTitleTextProperty(), actor.GetLabelTextProperty()):
            _use_font(prop)


def _splats(plotter, points, values, radius, options, shaded=False):
    """Particles as camera-facing splats of world radius ``radius``: flat discs or shaded spheres."""
    import pyvista as pv

    cloud = pv.PolyData(np.ascontiguousarray(points, dtype=float))
    cloud["value"] = values
    actor = plotter.add_mesh(cloud, scalars="value", style="points_gaussian", emissive=False,
                             render_points_as_spheres=shaded, **{**options, "lighting": shaded})  # fmt: skip
    if not shaded:  # a sharp disc in the exact colour-map colour, not the default blurred gaussian
        actor.mapper.SetSplatShaderCode("//VTK::Color::Impl\n"
                                        "if (dot(offsetVCVSOutput.xy, offsetVCVSOutput.xy) > 1.0) { discard; }\n")
    actor.prop.opacity = 1.0  # pyvista's 0.9999 would blend overlapping splats
    actor.mapper.scale_factor = radius


def _arrows(plotter, uv, velocity, axes, level, width, height, count=24):
    """Bin-averaged in-plane velocity on a grid of ``count`` bins across the width.

    The longest arrow fills its bin in every frame: the arrows show the flow's
    direction and relative strength; the colours give the speed.
    """
    import pyvista as pv

    nx, nz = count, max(2, round(count * height / width))
    bins = np.clip((uv[:, 0] / width * nx).astype(int), 0, nx - 1) * nz
    bins += np.clip((uv[:, 1] / height * nz).astype(int), 0, nz - 1)
    counts = np.bincount(bins, minlength=nx * nz)
    used = np.flatnonzero(counts)
    mean = [np.bincount(bins, velocity[:, axis], nx * nz)[used] / counts[used] for axis in axes]
    vmax = float(np.max(np.hypot(*mean), initial=0.0))
    if not vmax > 0:
        return
    centres = np.column_stack([(used // nz + 0.5) * width / nx, (used % nz + 0.5) * height / nz])
    glyphs = pv.PolyData(_embed(centres, axes, level))
    glyphs["vectors"] = _embed(np.column_stack(mean), axes, 0.0)
    factor = 0.9 * min(width / nx, height / nz) / vmax
    arrows = glyphs.glyph(orient="vectors", scale="vectors", factor=factor,
                          geom=pv.Arrow(tip_length=0.35, tip_radius=0.16, shaft_radius=0.06))  # fmt: skip
    if arrows.n_points:
        plotter.add_mesh(arrows, color="white", lighting=False)


def _box(plotter, axes, lo, hi, level, colour):
    """A flat rectangle [lo, hi] of the plane, at ``level`` along its normal."""
    import pyvista as pv

    bounds = [level, level] * 3
    for axis, a, b in zip(axes, lo, hi):
        bounds[2 * axis], bounds[2 * axis + 1] = a, b
    plotter.add_mesh(pv.Box(bounds), color=colour, lighting=False)


def _cell_frame(plotter, axes, width, height, thickness, periodic, plates, level, toward):
    """White masks over what spills out of the cell (periodic images, discs), then plates and side walls."""
    far = 2.0 * (width + height)
    for lo, hi in (((-far, -far), (0.0, far)), ((width, -far), (far, far)), ((-far, -far), (far, 0.0)),
                   ((-far, height), (far, far))):  # fmt: skip
        _box(plotter, axes, lo, hi, level, "white")
    if plates:
        level += toward * 0.5 * thickness  # in front of the masks
        _box(plotter, axes, (0.0, -thickness), (width, 0.0), level, _colour("coolwarm", 1.0))
        _box(plotter, axes, (0.0, height), (width, height + thickness), level, _colour("coolwarm", 0.0))
        if not periodic:
            for x in (-0.5 * thickness, width):
                _box(plotter, axes, (x, -thickness), (x + 0.5 * thickness, height + thickness), level, (0.45, 0.45, 0.45))
        import pyvista as pv

        level += toward * 0.5 * thickness
        edges = [((0.0, z), (width, z)) for z in (-thickness, 0.0, height, height + thickness)]
        edges += [((x, z), (x, z + thickness)) for x in (0.0, width) for z in (-thickness, height)]
        for ends in edges:  # crisp plate outlines
            line = pv.Line(*_embed(np.array(ends, dtype=float), axes, level))
            plotter.add_mesh(line, color="black", line_width=1.5, lighting=False)


def _view_plane(plotter, axes, toward, bounds, size, fill=(0.9, 0.62), centre=0.54):
    """Parallel camera on the plane of ``axes`` (height up, x right) fitting ``bounds`` in ``fill``."""
    (x0, x1), (z0, z1) = bounds
    visible = max((z1 - z0) / fill[1], (x1 - x0) / (fill[0] * size[0] / size[1]))  # world height of the view
    focus = _embed(np.array([[0.5 * (x0 + x1), 0.5 * (z0 + z1) - (centre - 0.5) * visible]]), axes, 0.0)[0]
    eye = focus.copy()
    eye[3 - axes[0] - axes[1]] += toward * 10.0 * visible
    plotter.camera_position = [tuple(eye), tuple(focus), tuple(_embed(np.array([[0.0, 1.0]]), axes, 0.0)[0])]
    plotter.enable_parallel_projection()
    plotter.camera.parallel_scale = 0.5 * visible
    plotter.camera.clipping_range = (5.0 * visible, 15.0 * visible)


def _perspective(plotter, points, values, options, spacing, width, depth, height, thickness):
    """All fluid particles as shaded spheres between the plates, seen from the front right, above."""
    import pyvista as pv

    _splats(plotter, points, values, 0.6 * spacing, {**options, "show_scalar_bar": False}, shaded=True)
    for lo, hi, end in ((-thickness, 0.0, 1.0), (height, height + thickness, 0.0)):
        plotter.add_mesh(pv.Box((0.0, width, 0.0, depth, lo, hi)), color=_colour("coolwarm", end))
    plotter.add_mesh(pv.Box((0.0, width, 0.0, depth, -thickness, height + thickness)).outline(), color="black")
    centre = np.array([0.5 * width, 0.5 * depth, 0.5 * height])
    plotter.camera_position = [tuple(centre + np.array([0.55, -1.0, 0.5])), tuple(centre), (0, 0, 1)]
    plotter.reset_camera()  # fit the whole cell in the panel, then fill it
    plotter.camera.zoom(1.1)


def render_frame(frame_data, field, t_cold, t_hot, time, rayleigh, dim, height, widths, speed_range=None,
                 size=(1280, 720), path=None, *, periodic=True, spacing=None, arrows=True, annotate=True,
                 style="field"):  # fmt: skip
    """Render one particle frame off-screen; returns the (rows, columns, 3) uint8 image.

    Parameters
    ----------
    frame_data : dict of array
        :meth:`rbcsph.output.vtu.Frame.load` of a fluid-particle frame.
    field : {"temperature", "velocity"}
    t_cold, t_hot : float
        Plate temperatures [K]: the fixed colour range of temperature frames.
    time, rayleigh : float
        Simulation time [s] and Ra, printed on the image.
    dim, height, widths : int, float, sequence of float
        The cell: dimension, L [m] and (W,) or (W, D) [m].
    speed_range : float or (float, float), optional
        Fixed speed colour range [m/s] (a float: the maximum); default this frame's
        maximum rounded up by :func:`nice_ceiling`.
    size : (int, int)
        Image width and height [pixels].
    path : path, optional
        Also write the image there as PNG (atomically).
    periodic : bool
        Periodic sides (else grey adiabatic side walls are drawn).
    spacing : float, optional
        Particle spacing [m]; default (fluid volume / particle count)^(1/dim).
    arrows : bool
        Velocity arrows on speed frames (bin averages ~50 pixels apart, scaled to the frame's fastest).
    annotate : bool
        Plates, colour bar and text; False renders the bare field.
    style : {"field", "particles"}
        Interpolated continuous field or particle discs (module docstring).
    """
    if field not in FIELDS or style not in ("field", "particles"):
        raise ValueError(f"field must be one of {tuple(FIELDS)} and style 'field' or 'particles'")
    check_rendering()
    import pyvista as pv

    cmap, label = FIELDS[field]
    points, values = np.asarray(frame_data["points"], dtype=float), _values(frame_data, field)
    velocity = np.asarray(frame_data["velocity"], dtype=float)
    width, depth = float(widths[0]), float(widths[1]) if dim == 3 else 0.0
    spacing = spacing or (height * width * (depth if dim == 3 else 1.0) / max(len(points), 1)) ** (1.0 / dim)
    values, clim, label = _colour_range(field, values, label, t_cold, t_hot, speed_range)
    font, thickness = max(8, round(20 * size[1] / 720)), 0.03 * height
    bar = None
    if annotate:
        bar = dict(title=label, vertical=False, position_x=0.3 if dim == 2 else 0.15, position_y=0.02,
                   width=0.4 if dim == 2 else 0.7, height=0.13, n_labels=5, fmt=_tick_format(*clim), color="black",
                   title_font_size=font, label_font_size=round(0.9 * font), unconstrained_font_size=True)  # fmt: skip
    axes, level = ((0, 1), 0.0) if dim == 2 else ((0, 2), 0.5 * depth)
    toward = 1.0 if dim == 2 else -1.0  # the camera side of the plane, so that x runs to the right
    plane = slice(None) if dim == 2 else np.abs(points[:, 1] - level) < spacing  # the mid-plane slab
    arrow_uv, plane_velocity = points[plane][:, axes], velocity[plane]
    uv, plane_values = _filled_plane(arrow_uv, values[plane], field, width, height, spacing, periodic, style,
                                     t_hot, t_cold)  # fmt: skip
    theme = pv.themes.DocumentTheme()  # a private theme object: white background, black text
    shape = (1, 1) if dim == 2 else (1, 2)
    plotter = pv.Plotter(off_screen=True, window_size=tuple(size), theme=theme, shape=shape, border=False)
    try:
        _add_plane(plotter, uv, plane_values, axes, level, cmap, clim, spacing, style, bar)
        if field == "velocity" and arrows:
            count = max(8, min(40, round(size[0] / shape[1] / 50)))  # arrows ~50 pixels apart
            _arrows(plotter, arrow_uv, plane_velocity, axes, level + toward * spacing, width, height, count)
        _cell_frame(plotter, axes, width, height, thickness, periodic, annotate, level + toward * 2 * spacing, toward)
        _view_plane(plotter, axes, toward, ((0.0, width), (-thickness, height + thickness)),
                    (size[0] / shape[1], size[1]))  # fmt: skip
        if annotate:
            _text(plotter, f"t = {time:.4g} s", (0.02, 0.92), font)
        if dim == 3:
            if annotate:
                _text(plotter, "mid-plane y = D/2", (0.02, 0.86), round(0.8 * font))
            plotter.subplot(0, 1)
            _perspective(plotter, points, values, dict(cmap=cmap, clim=clim), spacing, width, depth, height,
                         thickness)  # fmt: skip
        if annotate:
            _text(plotter, _format_rayleigh(rayleigh), (0.98, 0.92), font, right=True)
        image = plotter.screenshot(return_img=True)
    finally:
        plotter.close()
    if path is not None:
        import imageio.v3 as iio

        atomic_write_bytes(path, iio.imwrite("<bytes>", image, extension=".png"))
    return image


def _colour_range(field, values, label, t_cold, t_hot, speed_range):
    """(values, colour range, bar label): the plates' range for temperature; for speed the
    given range or the frame's maximum rounded up, in readable units (0.0 - 4.4 mm/s
    rather than 0.000000 - 0.004400 m/s)."""
    if field == "temperature":
        return values, (float(t_cold), float(t_hot)), label
    if speed_range is None:
        clim = (0.0, nice_ceiling(float(np.max(values, initial=0.0))))
    elif np.ndim(speed_range) == 0:
        clim = (0.0, float(speed_range) if speed_range > 0 else 1e-12)
    else:
        clim = (float(speed_range[0]), float(speed_range[1]))
    unit, scale = ("m/s", 1.0) if clim[1] >= 0.1 else ("mm/s", 1e3) if clim[1] >= 1e-4 else ("µm/s", 1e6)
    return values * scale, (clim[0] * scale, clim[1] * scale), f"speed [{unit}]"


def _filled_plane(uv, values, field, width, height, spacing, periodic, style, t_hot, t_cold):
    """The plane's points and values, with the images of the particles near periodic sides
    (they fill the cell to its edges) and, for the continuous field, the walls' values."""
    if periodic:
        left, right = np.flatnonzero(uv[:, 0] < 2 * spacing), np.flatnonzero(uv[:, 0] > width - 2 * spacing)
        uv = np.concatenate([uv, uv[left] + [width, 0.0], uv[right] - [width, 0.0]])
        values = np.concatenate([values, values[left], values[right]])
    if style == "field":
        extra_uv, extra_values = _walls(uv, values, field, width, height, spacing, periodic, t_hot, t_cold)
        uv, values = np.concatenate([uv, extra_uv]), np.concatenate([values, extra_values])
    return uv, values


def _text(plotter, text, position, font, right=False):
    actor = plotter.add_text(text, position=position, viewport=True, font_size=font, color="black")
    _use_font(actor.GetTextProperty())
    if right:
        actor.GetTextProperty().SetJustificationToRight()


def _use_font(prop) -> None:
    """Matplotlib's DejaVu Sans: VTK's built-in "Arial" here draws brackets as parentheses."""
    from matplotlib import font_manager

    prop.SetFontFamily(4)  # VTK_FONT_FILE
    prop.SetFontFile(font_manager.findfont("DejaVu Sans"))
