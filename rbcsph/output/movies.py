"""Rendering whole runs: PNG series, movies, and frames drawn during a run.

:func:`render_run` draws every K-th particle frame of a finished (or running)
run with :func:`rbcsph.output.render.render_frame`; :func:`write_movie` assembles PNGs
into a GIF or MP4; :class:`LiveRenderer` is a simulation writer that draws the
latest frame every ``render.every`` outputs.
"""

from __future__ import annotations

import errno
import json
import math
import os
from pathlib import Path

import numpy as np

from rbcsph.output.files import atomic_write_bytes
from rbcsph.output.render import FIELDS, RenderError, check_rendering, nice_ceiling, render_frame


def render_run(out_dir, fields=("temperature", "velocity"), every=1, size=(1280, 720), movie=None, fps=10,
               **options) -> list[Path]:  # fmt: skip
    """Render every ``every``-th particle frame of a run into ``out_dir/frames``.

    Writes ``frames/{field}_{k:05d}.png`` (k: the particle frame number). The
    temperature range is the case's plates, Ra comes from ``summary.json``
    (else the case), the speed range is the maximum speed over all frames
    rounded up by :func:`nice_ceiling`. ``movie`` also assembles the PNGs into
    animations at ``fps`` frames per second, one per field: ".gif" or ".mp4"
    gives ``out_dir/{field}.gif``; a file name (relative to the current
    folder) is used as is for one field and as ``{stem}_{field}{suffix}`` for
    several. mp4 needs imageio-ffmpeg. ``options`` go to :func:`render_frame`.
    Returns the PNG paths, then the movie paths.
    """
    from rbcsph.config.case import load_case
    from rbcsph.output.vtu import read_frames

    out_dir = Path(out_dir)
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    unknown = set(fields) - set(FIELDS)
    if unknown:
        raise ValueError(f"unknown fields {sorted(unknown)}: choose from {tuple(FIELDS)}")
    frames = read_frames(out_dir)
    if not frames:
        raise FileNotFoundError(errno.ENOENT, "no particle frames", str(out_dir / "particles.pvd"))
    movies = _movie_paths(out_dir, movie, fields) if movie else {}
    check_rendering()
    case = load_case(out_dir / "case.resolved.toml")
    c = case.cell
    widths = (c.aspect_ratio * c.height,) + ((c.depth_ratio * c.height,) if case.dim == 3 else ())
    speed = None
    if "velocity" in fields:  # one range for the whole run, rounded up to round ticks
        speed = nice_ceiling(max(float(np.max(f.load()["speed"], initial=0.0)) for f in frames))
    rayleigh = _rayleigh(out_dir, case)
    written = {field: [] for field in fields}
    for frame in frames[::every]:
        data = frame.load()
        for field in fields:
            path = out_dir / "frames" / f"{field}_{frame.index:05d}.png"
            render_frame(data, field, case.plates.t_cold, case.plates.t_hot, frame.time, rayleigh, case.dim, c.height,
                         widths, speed, size, path, periodic=c.sides == "periodic", **options)  # fmt: skip
            written[field].append(path)
    for field, path in movies.items():
        write_movie(written[field], path, fps)
    return [p for field in fields for p in written[field]] + list(movies.values())


def _rayleigh(out_dir: Path, case) -> float:
    """Ra of the run: summary.json, else the case's input, else the fluid model (needs Taichi)."""
    try:
        value = json.loads((out_dir / "summary.json").read_text())["rayleigh"]
        if value is not None and math.isfinite(value):
            return float(value)
    except (OSError, ValueError, KeyError, TypeError):
        pass
    if case.fluid.rayleigh is not None:
        return float(case.fluid.rayleigh)
    from rbcsph.fluids.model import build_fluid
    from rbcsph.config.runtime import current_settings, init_taichi

    if current_settings() is None:  # never re-initialise a live runtime
        init_taichi()
    return build_fluid(case).rayleigh


def _movie_paths(out_dir: Path, movie, fields) -> dict[str, Path]:
    text = str(movie)
    if text.lstrip(".").lower() in ("gif", "mp4"):
        return {field: out_dir / f"{field}.{text.lstrip('.').lower()}" for field in fields}
    path = Path(movie)
    if path.suffix.lower() not in (".gif", ".mp4"):
        raise ValueError(f"movie must end in .gif or .mp4, got {movie!r}")
    if len(fields) == 1:
        return {fields[0]: path}
    return {field: path.with_name(f"{path.stem}_{field}{path.suffix}") for field in fields}


def write_movie(images, path, fps=10) -> Path:
    """Assemble PNG files into a GIF (Pillow) or MP4 (imageio-ffmpeg), written atomically."""
    import imageio.v2 as imageio
    import imageio.v3 as iio

    path = Path(path)
    if not images:
        raise ValueError("no images for the movie")
    if path.suffix.lower() == ".gif":
        frames = [iio.imread(p)[..., :3] for p in images]
        atomic_write_bytes(path, iio.imwrite("<bytes>", frames, extension=".gif", duration=1000.0 / fps, loop=0))
        return path
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        raise RenderError("mp4 movies need imageio-ffmpeg (pip install imageio-ffmpeg); or use .gif") from None
    temporary = path.with_name(f".{path.stem}.{os.getpid()}.tmp.mp4")
    try:
        with imageio.get_writer(temporary, format="FFMPEG", fps=fps, codec="libx264", quality=8,
                                pixelformat="yuv420p", macro_block_size=16) as writer:  # fmt: skip
            for p in images:
                writer.append_data(iio.imread(p)[..., :3])
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)
    return path


class LiveRenderer:
    """Writer that renders the newest particle frame every ``every`` outputs.

    Must come after the :class:`rbcsph.output.vtu.ParticleWriter` in
    ``simulation.writers``. The speed range of live frames is fixed in advance
    at 0.5 U_ff (rounded up), since the run's maximum is not known yet;
    ``python -m rbcsph render`` redraws with the run's own range.
    """

    def __init__(self, every: int, fields=("temperature", "velocity"), size=(1280, 720)):
        self.every = int(every)
        self.fields = tuple(fields)
        self.size = tuple(size)
        self._calls = 0

    def __call__(self, simulation) -> list[Path]:
        from rbcsph.output.vtu import read_frames

        self._calls += 1
        if self.every < 1 or (self._calls - 1) % self.every:
            return []
        check_rendering()
        frame = read_frames(simulation.output)[-1]
        case, data = simulation.case, frame.load()
        speed = nice_ceiling(0.5 * simulation.fluid.free_fall_velocity) or None
        written = []
        for field in self.fields:
            path = simulation.output / "frames" / f"{field}_{frame.index:05d}.png"
            render_frame(data, field, case.plates.t_cold, case.plates.t_hot, frame.time, simulation.fluid.rayleigh,
                         case.dim, simulation.geometry.height, simulation.geometry.widths, speed, self.size, path,
                         periodic=simulation.geometry.periodic, spacing=simulation.geometry.spacing)  # fmt: skip
            written.append(path)
        return written
