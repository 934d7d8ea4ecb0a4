"""Particle frames: VTU round trip, PVD collections, resume, atomic writes."""

from pathlib import Path

import meshio
import numpy as np
import pytest

from rbcsph.output.vtu import ParticleWriter, read_frames, read_pvd
from rbcsph.sph.particles import FLUID
from rbcsph.build import build_simulation

QUICKSTART = Path(__file__).parents[1] / "cases" / "quickstart.toml"


@pytest.fixture(scope="module")
def sim(tmp_path_factory, small_case):
    return build_simulation(small_case(), output=tmp_path_factory.mktemp("run"), write=True)


def no_temporaries(folder: Path) -> bool:
    return not [p for p in folder.iterdir() if p.name.startswith(".") or p.suffix == ".tmp"]


def expected(sim, select):
    s = sim.solver
    position = s.get("position")[select]
    points = np.zeros((len(position), 3))
    points[:, :2] = position  # 2-D (x, z) -> VTK (x, y, 0)
    velocity = np.zeros_like(points)
    velocity[:, :2] = s.get("velocity")[select]
    return {
        "points": points,
        "velocity": velocity,
        "speed": np.linalg.norm(velocity, axis=1),
        "temperature": s.get("temperature")[select],
        "density": s.get("density")[select],
        "pressure": s.get("pressure")[select],
        "specific_entropy": s.get("entropy")[select] / s.get("mass")[select],
        "kind": s.get("kind")[select],
        "identity": s.get("identity")[select],
    }


def test_round_trip_fluid_and_walls(sim, tmp_path):
    sim.solver.run(steps=3)  # moving particles, a non-zero velocity field
    writer = ParticleWriter(tmp_path)
    path = writer(sim)
    assert path == tmp_path / "particles_00000.vtu"
    kind = sim.solver.get("kind")
    for name, select in (("particles", kind == FLUID), ("walls", kind != FLUID)):
        [frame] = read_frames(tmp_path, name)
        assert frame.time == sim.solver.time and frame.index == 0
        data = frame.load()
        for key, value in expected(sim, select).items():
            np.testing.assert_array_equal(data[key], value, err_msg=f"{name}: {key}")
    assert np.any(read_frames(tmp_path)[0].load()["speed"] > 0)
    walls = read_frames(tmp_path, "walls")[0].load()
    assert set(np.unique(walls["plate"])) == {-1, 1}  # periodic: plates only
    mesh = meshio.read(tmp_path / "particles_00000.vtu")
    assert mesh.cells[0].type == "vertex" and len(mesh.cells[0].data) == np.count_nonzero(kind == FLUID)
    assert no_temporaries(tmp_path)


def test_collection_lists_every_frame(sim, tmp_path):
    writer = ParticleWriter(tmp_path, write_walls=False)
    times = []
    for _ in range(3):
        writer(sim)
        times.append(sim.solver.time)
        sim.solver.run(steps=2)
    entries = read_pvd(tmp_path / "particles.pvd")
    assert [t for t, _ in entries] == times and np.all(np.diff(times) > 0)
    assert [f.name for _, f in entries] == [f"particles_{k:05d}.vtu" for k in range(3)]
    assert all(f.exists() for _, f in entries)
    assert not (tmp_path / "walls.pvd").exists() and not list(tmp_path.glob("walls_*"))
    pv = pytest.importorskip("pyvista")  # VTK's own reader (ParaView's) sees the same collection
    reader = pv.get_reader(tmp_path / "particles.pvd")
    assert list(reader.time_values) == times
    reader.set_active_time_value(times[-1])
    assert reader.read()[0].n_points == np.count_nonzero(sim.solver.get("kind") == FLUID)
    assert no_temporaries(tmp_path)


def test_resume_appends_and_drops_later_frames(sim, tmp_path):
    checkpoint = tmp_path / "checkpoint.npz"
    first = ParticleWriter(tmp_path)
    first(sim)
    sim.solver.run(steps=2)
    first(sim)
    sim.save_checkpoint(checkpoint)
    t_checkpoint = sim.solver.time
    sim.solver.run(steps=4)
    first(sim)  # frame 2, later lost: the run is "killed" before its next checkpoint
    t_lost = sim.solver.time
    # A new writer on a resumed run: the first frame it writes lies before the lost one.
    sim.load_checkpoint(checkpoint)
    sim.solver.run(steps=2)
    resumed = ParticleWriter(tmp_path)
    resumed(sim)
    assert t_checkpoint < sim.solver.time < t_lost
    for kind in ("particles", "walls"):
        frames = read_frames(tmp_path, kind)
        assert [f.index for f in frames] == [0, 1, 2]
        assert frames[-1].time == sim.solver.time
        assert sorted(p.name for p in tmp_path.glob(f"{kind}_*.vtu")) == [f.path.name for f in frames]
    # Continuing in the same folder appends after the last frame.
    sim.solver.run(steps=2)
    ParticleWriter(tmp_path)(sim)
    frames = read_frames(tmp_path)
    assert [f.index for f in frames] == [0, 1, 2, 3] and np.all(np.diff([f.time for f in frames]) > 0)
    np.testing.assert_array_equal(frames[-1].load()["temperature"], expected(sim, sim.solver.get("kind") == FLUID)[
        "temperature"])
    # A frame at the current time is rewritten, not duplicated.
    ParticleWriter(tmp_path)(sim)
    assert [f.index for f in read_frames(tmp_path)] == [0, 1, 2, 3]
    assert no_temporaries(tmp_path)


def test_killed_write_leaves_valid_collection(sim, tmp_path, monkeypatch):
    writer = ParticleWriter(tmp_path)
    writer(sim)
    before = (tmp_path / "particles.pvd").read_bytes()

    def killed(path, mesh, **kwargs):
        Path(path).write_bytes(b"<?xml half a file")
        raise KeyboardInterrupt

    monkeypatch.setattr(meshio, "write", killed)
    sim.solver.run(steps=1)
    with pytest.raises(KeyboardInterrupt):
        writer(sim)
    monkeypatch.undo()
    assert (tmp_path / "particles.pvd").read_bytes() == before
    assert [f.index for f in read_frames(tmp_path)] == [0] and not (tmp_path / "particles_00001.vtu").exists()
    read_frames(tmp_path)[0].load()
    assert no_temporaries(tmp_path)


def test_a_run_writes_a_frame_at_each_output_time(tmp_path_factory, small_case):
    """The builder schedules the writer: a frame at t = 0 and one per output interval."""
    case = small_case(run={"max_steps": 12}, output={"interval": 1e-3, "diagnostics_every": 4})
    out = tmp_path_factory.mktemp("hooked")
    simulation = build_simulation(case, output=out, write=True)
    simulation.run()
    times = [f.time for f in read_frames(out)]
    assert times[0] == 0.0 and len(times) == 1 + int(simulation.solver.time / 1e-3 + 1e-9)
    assert len(read_frames(out, "walls")) == len(times)


def test_python_api_and_cli_write_the_same_run_directory(tmp_path):
    """build_simulation(case).run() and `python -m rbcsph CASE` give the same files, the same
    diagnostics to the last bit and the same frames (rendered ones included)."""
    import json

    from rbcsph.cli import main
    from rbcsph.config.case import load_case

    overrides = ["resolution.particles_per_height=12", "initial.settle_time=0.5", "run.max_steps=16",
                 "output.interval=0.002", "output.diagnostics_every=4", "render.every=2", "render.size=[320, 180]"]  # fmt: skip
    api, cli = tmp_path / "api", tmp_path / "cli"
    build_simulation(load_case(QUICKSTART, overrides), output=api).run()
    assert main([str(QUICKSTART), "--out", str(cli), "--no-progress", *(a for o in overrides for a in ("--set", o))]) == 0

    def files(folder):
        return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())

    assert files(api) == files(cli) and "frames/temperature_00002.png" in files(api)
    for name in ("diagnostics.csv", "case.resolved.toml", "run.json", "particles.pvd"):
        assert (api / name).read_bytes() == (cli / name).read_bytes(), name
    summaries = [json.loads((folder / "summary.json").read_text()) for folder in (api, cli)]
    assert summaries[0].keys() == summaries[1].keys() and summaries[0]["status"] == "completed"
