"""Off-screen frames, movies and run plots from a short run of a small cell."""

import warnings

import imageio.v3 as iio
import matplotlib
import numpy as np
import pytest

from rbcsph.output import render
from rbcsph.output.vtu import ParticleWriter, read_frames
from rbcsph.output.plots import plot_kinetic_energy, plot_nusselt, plot_run
from rbcsph.output.movies import render_run, write_movie
from rbcsph.output.render import RenderError, check_rendering, render_frame
from rbcsph.build import build_simulation

SIZE = (480, 270)
HOT, COLD = (np.array(matplotlib.colormaps["coolwarm"](v)[:3]) * 255 for v in (1.0, 0.0))


@pytest.fixture(scope="module")
def rendering():
    try:
        check_rendering()
    except RenderError as exc:
        pytest.skip(str(exc))


@pytest.fixture(scope="module")
def run(tmp_path_factory, small_case):
    """A run of 16 steps with a particle frame every 4 steps or so (5 frames) and diagnostics."""
    out = tmp_path_factory.mktemp("run")
    sim = build_simulation(small_case(run={"max_steps": 16}, output={"interval": 1e-3, "diagnostics_every": 2}),
                           output=out, write=True)  # fmt: skip
    sim.run()
    return sim, out


def cell_args(sim):
    g, plates = sim.geometry, sim.description
    return dict(t_cold=plates.t_cold, t_hot=plates.t_hot, rayleigh=sim.fluid.rayleigh, dim=g.dim, height=g.height,
                widths=g.widths)  # fmt: skip


def near(image, colour, tolerance=25.0):
    return np.linalg.norm(image.astype(float) - colour, axis=2) < tolerance


def test_conduction_temperature_frame(rendering, run, tmp_path):
    sim, out = run
    frame = read_frames(out)[0]  # t = 0: at rest, conduction profile (+ the 2 % perturbation)
    assert frame.time == 0.0
    path = tmp_path / "temperature.png"
    image = render_frame(frame.load(), "temperature", time=frame.time, size=SIZE, path=path, **cell_args(sim))
    assert image.shape == (SIZE[1], SIZE[0], 3) and image.dtype == np.uint8
    assert iio.imread(path).shape[:2] == (SIZE[1], SIZE[0])
    assert image.std() > 20
    assert near(image, HOT).any() and near(image, COLD).any()
    # The bare field: both ends of the map from the fluid itself, hot at the bottom (the cell upright).
    bare = render_frame(frame.load(), "temperature", time=0.0, size=SIZE, annotate=False, **cell_args(sim))
    hot, cold = near(bare, HOT, 40.0), near(bare, COLD, 40.0)
    assert hot.sum() > 100 and cold.sum() > 100
    rows = np.arange(SIZE[1])[:, None]
    assert np.mean(np.broadcast_to(rows, hot.shape)[hot]) > np.mean(np.broadcast_to(rows, cold.shape)[cold])
    # The particle style shows the same ends.
    discs = render_frame(frame.load(), "temperature", time=0.0, size=SIZE, annotate=False, style="particles",
                         **cell_args(sim))  # fmt: skip
    assert near(discs, HOT, 40.0).sum() > 50 and near(discs, COLD, 40.0).sum() > 50


def test_rotating_velocity_frame(rendering, run, tmp_path):
    sim, _ = run
    p = sim.solver.particles
    g = sim.geometry
    centre = np.array([0.5 * g.widths[0], 0.5 * g.height])
    offset = p.get("position") - centre  # the solver's current order
    rotation = 20.0 * np.column_stack([-offset[:, 1], offset[:, 0]])  # solid body, 20 rad/s
    p.set("velocity", rotation)
    ParticleWriter(tmp_path)(sim)
    data = read_frames(tmp_path)[0].load()
    speed = np.linalg.norm(data["velocity"], axis=1)
    np.testing.assert_allclose(data["speed"], speed)
    bare = render_frame(data, "velocity", time=sim.solver.time, speed_range=speed.max(), size=SIZE, annotate=False,
                        arrows=False, **cell_args(sim))  # fmt: skip
    inner = bare[SIZE[1] // 3 : 2 * SIZE[1] // 3, SIZE[0] // 3 : 2 * SIZE[0] // 3].astype(float)
    assert inner.std(axis=(0, 1)).max() > 15  # slow centre, fast rim
    assert len(np.unique(inner.reshape(-1, 3), axis=0)) > 50
    full = render_frame(data, "velocity", time=sim.solver.time, speed_range=speed.max(), size=(1280, 720),
                        path=tmp_path / "velocity.png", **cell_args(sim))  # fmt: skip
    assert full.std() > 20 and (tmp_path / "velocity.png").exists()


def test_render_run_writes_every_frame_and_field(rendering, run):
    _, out = run
    frames = read_frames(out)
    assert len(frames) >= 3
    paths = render_run(out, size=SIZE)
    assert paths == [out / "frames" / f"{field}_{f.index:05d}.png" for field in ("temperature", "velocity")
                     for f in frames]  # fmt: skip
    for path in paths:
        assert iio.imread(path).shape == (SIZE[1], SIZE[0], 3)
    assert not list((out / "frames").glob(".*"))


def test_render_run_gif(rendering, run):
    _, out = run
    count = len(read_frames(out)[::2])
    paths = render_run(out, fields=("temperature",), every=2, size=SIZE, movie=out / "movie.gif")
    assert paths[-1] == out / "movie.gif" and len(paths) == count + 1
    assert iio.imread(out / "movie.gif", index=None).shape[:3] == (count, SIZE[1], SIZE[0])


def test_render_run_mp4(rendering, run):
    pytest.importorskip("imageio_ffmpeg")
    import imageio.v2 as imageio

    _, out = run
    count = len(read_frames(out))
    paths = render_run(out, fields=("temperature", "velocity"), size=SIZE, movie=".mp4")
    assert paths[-2:] == [out / "temperature.mp4", out / "velocity.mp4"]
    for movie in paths[-2:]:
        with imageio.get_reader(movie) as reader:
            assert reader.count_frames() == count


def test_mp4_without_ffmpeg_is_a_clear_error(run, tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails
    png = tmp_path / "a.png"
    iio.imwrite(png, np.zeros((16, 16, 3), np.uint8))
    with pytest.raises(RenderError, match="imageio-ffmpeg"):
        write_movie([png], tmp_path / "a.mp4")


def test_probe_crash_is_a_render_error(monkeypatch):
    """A segfaulting test render raises RenderError here instead of killing this process."""
    monkeypatch.setattr(render, "_PROBE", "import os, signal\nos.kill(os.getpid(), signal.SIGSEGV)\n")
    monkeypatch.setattr(render, "_probe_result", None)
    with pytest.raises(RenderError, match="off-screen rendering unavailable: .*signal 11"):
        check_rendering()
    with pytest.raises(RenderError):  # cached: not probed again
        render_frame({"points": np.zeros((1, 3)), "velocity": np.zeros((1, 3)), "temperature": np.zeros(1)},
                     "temperature", 0, 1, 0, 1, 2, 1, (1,))  # fmt: skip


def test_plot_run(run):
    _, out = run
    paths = plot_run(out)
    assert [p.name for p in paths] == ["nusselt.png", "kinetic_energy.png", "temperature_profile.png"]
    for path in paths:
        image = iio.imread(path)
        assert image.shape[0] > 500 and image.std() > 10


def test_plots_of_a_single_diagnostics_row(tmp_path):
    # A run stopped after its first row has no time span; matplotlib warned of a singular x range.
    one = {name: np.array([value]) for name, value in (("time", 0.0), ("nusselt_bottom", 1.0), ("nusselt_top", 1.0),
                                                       ("nusselt_volume", 1.0), ("kinetic_energy", 1e-9))}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for path in (plot_nusselt(one, tmp_path / "nu.png"), plot_kinetic_energy(one, tmp_path / "ke.png", 2)):
            assert iio.imread(path).shape[0] > 500


def test_side_walls_and_3d_frames(rendering, run):
    sim, out = run
    data = read_frames(out)[-1].load()
    walled = render_frame(data, "temperature", time=0.0, size=SIZE, periodic=False, **cell_args(sim))
    assert near(walled, np.array([0.45, 0.45, 0.45]) * 255, 10.0).sum() > 50  # the grey adiabatic side walls
    # A synthetic 3-D conduction state with a roll, on a cubic lattice (no 3-D solver needed).
    height, width = 0.01, 0.015
    axes = [np.arange(0.5, n) * height / 10 for n in (15, 15, 10)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    x, z = points[:, 0] - width / 2, points[:, 2] - height / 2
    velocity = np.column_stack([-z, np.zeros_like(z), x])
    frame = {"points": points, "velocity": velocity, "temperature": 305.0 - 10.0 * points[:, 2] / height}
    for field in ("temperature", "velocity"):
        image = render_frame(frame, field, 295.0, 305.0, 1.5, 1e6, 3, height, (width, width), size=(640, 360))
        assert image.shape == (360, 640, 3) and image.std() > 20
        if field == "temperature":
            assert near(image, HOT, 40.0).sum() > 100 and near(image, COLD, 40.0).sum() > 100


def test_live_renderer_draws_the_newest_frame(rendering, run):
    """render.every: a frame drawn during a run, after the particle writer (its schedule:
    tests/test_schedules.py)."""
    from rbcsph.output.movies import LiveRenderer

    sim, out = run
    (first,) = LiveRenderer(fields=("temperature",), size=SIZE)(sim)
    assert first.name == f"temperature_{read_frames(out)[-1].index:05d}.png"
    image = iio.imread(first)
    assert image.shape[:2] == (SIZE[1], SIZE[0]) and image.std() > 5
