"""Rendering whole runs: PNG series, movies, and frames drawn during a run.

:func:`render_run` draws every K-th particle frame of a finished (or running)
run with :func:`rbcsph.output.render.render_frame`; :func:`write_movie` assembles PNGs
into a GIF or MP4; :class:`LiveRenderer` is a simulation writer that draws the
latest frame every ``render.every`` outputs.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

import numpy as np

from rbcsph.errors import UserError
from rbcsph.output.files import atomic_path, atomic_write_bytes
from rbcsph.output.render import FIELDS, RenderError, check_rendering, nice_ceiling, render_frame


def render_run(out_dir, fields=("temperature", "velocity"), every=1, size=(1280, 720), movie=None, fps=10,
               **options) -> list[Path]:  # fmt: skip
    """Render every ``every``-th particle frame of a run into ``out_dir/frames``.

    Writes ``frames/{field}_{k:05d}.png`` (k: the particle frame number). The
    temperature range is the plates', the cell and Ra come from the run's
    ``run.json`` (:class:`rbcsph.run.description.RunDescription`), the speed range
    is the maximum speed over all frames
    rounded up by :func:`nice_ceiling`. ``movie`` also assembles the PNGs into
    animations at ``fps`` frames per second, one per field: ".gif" or ".mp4"
    gives ``out_dir/{field}.gif``; a file name (relative to the current
    folder) is used as is for one field and as ``{stem}_{field}{suffix}`` for
    several. mp4 needs imageio-ffmpeg. ``options`` go to :func:`render_frame`.
    Returns the PNG paths, then the movie paths.
    """
    from rbcsph.output.vtu import read_frames
    from rbcsph.run.description import RunDescription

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
    d = RunDescription.read(out_dir)
    speed = None
    if "velocity" in fields:  # one range for the whole run, rounded up to round ticks
        speed = nice_ceiling(max(float(np.max(f.load()["speed"], initial=0.0)) for f in frames))
    written = {field: [] for field in fields}
    for frame in frames[::every]:
        data = frame.load()
        for field in fields:
            path = out_dir / "frames" / f"{field}_{frame.index:05d}.png"
            render_frame(data, field, d.t_cold, d.t_hot, frame.time, d.rayleigh, d.dim, d.height, d.widths, speed,
                         size, path, periodic=d.periodic, **options)  # fmt: skip
            written[field].append(path)
    for field, path in movies.items():
        write_movie(written[field], path, fps)
    return [p for field in fields for p in written[field]] + list(movies.values())


def _movie_paths(out_dir: Path, movie, fields) -> dict[str, Path]:
    text = str(movie)
    if text.lstrip(".").lower() in ("gif", "mp4"):
        return {field: out_dir / f"{field}.{text.lstrip('.').lower()}" for field in fields}
    path = Path(movie)
    if path.suffix.lower() not in (".gif", ".mp4"):
        raise UserError(f"--movie: must end in .gif or .mp4, got {movie!r}")
    try:  # before rendering every frame: can a file be made there at all?
        with atomic_path(path.with_name(f".{path.name}.probe")) as probe:
            probe.write_bytes(b"")
        path.with_name(f".{path.name}.probe").unlink()
    except OSError as error:
        raise UserError(f"--movie {movie}: cannot write there ({error.strerror or error})") from None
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
    """Scheduled action that renders the newest particle frame.

    Must run after the :class:`rbcsph.output.vtu.ParticleWriter` of the same output
    (rbcsph.build.outputs schedules it so). The speed range of live frames is fixed in advance
    at 0.5 U_ff (rounded up), since the run's maximum is not known yet;
    ``python -m rbcsph render`` redraws with the run's own range.
    """

    def __init__(self, fields=("temperature", "velocity"), size=(1280, 720)):
        self.fields = tuple(fields)
        self.size = tuple(size)

    def __call__(self, simulation) -> list[Path]:
        from rbcsph.output.vtu import read_frames

        check_rendering()
        frame = read_frames(simulation.output)[-1]
        d, data = simulation.description, frame.load()
        speed = nice_ceiling(0.5 * simulation.fluid.free_fall_velocity) or None
        written = []
        for field in self.fields:
            path = simulation.output / "frames" / f"{field}_{frame.index:05d}.png"
            render_frame(data, field, d.t_cold, d.t_hot, frame.time, d.rayleigh, d.dim, d.height, d.widths, speed,
                         self.size, path, periodic=d.periodic, spacing=d.spacing)  # fmt: skip
            written.append(path)
        return written
