"""Particle frames for ParaView: VTU files and PVD time collections via meshio.

Each output writes ``particles_{k:05d}.vtu`` (fluid particles) and, with
``write_walls``, ``walls_{k:05d}.vtu`` (wall particles), then rewrites
``particles.pvd`` / ``walls.pvd`` listing every frame with its simulation time.

Conventions
-----------
* Points are always 3-D. In 2-D rbcsph uses the axes (x, z) with z up; they
  are written as VTK (x, y, 0), i.e. **the VTK y axis is the height** and the
  cell stands upright in ParaView's default x-y view. In 3-D the axes are the
  same as rbcsph's (x, y, z), z up. Vectors (``velocity``) follow the points.
* Particles are written in creation order (``identity`` = 0, 1, ...), one VTK
  vertex cell each. Point data (SI units): ``velocity`` [m/s] (3-vector),
  ``speed`` [m/s], ``temperature`` [K], ``density`` [kg/m^3], ``pressure``
  [Pa], ``specific_entropy`` = S/m [J/(kg K)], ``kind``, ``identity`` and, for
  walls, ``plate`` (-1 bottom, +1 top, 0 side wall). ``TimeValue`` is field data.
* Walls are written every frame (they do not move, but their absorbed entropy
  changes), so each frame is self-contained.
* Every file is written to a temporary name and renamed into place, and the
  PVD is rewritten only after the frame's VTU files exist: a killed run leaves
  a valid collection of the frames written so far.
* Resume: a writer, new or not, drops every frame at a time >= the current
  simulation time (and deletes its files) and numbers the new frame after the
  last one kept. A frame at exactly the current time is thus rewritten rather
  than duplicated, since ParaView cannot show two frames at one time.
"""

from __future__ import annotations

import contextlib
import io
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import meshio
import numpy as np

from rbcsph.errors import DamagedFile
from rbcsph.output.files import atomic_path, atomic_write_bytes
from rbcsph.sph.particles import FLUID

KINDS = ("particles", "walls")
_INDEX = re.compile(r"_(\d+)\.vtu$")
_TIME_TOLERANCE = 1e-12  # relative: times equal up to round-off are the same output
#: Point data every frame has (besides the points), which the renderer and the plots read.
FRAME_ARRAYS = ("velocity", "speed", "temperature")


@dataclass(frozen=True)
class Frame:
    """One frame of a PVD collection.

    Attributes
    ----------
    time : float
        Simulation time [s].
    path : Path
        The ``.vtu`` file.
    index : int
        Frame number k of ``{kind}_{k:05d}.vtu``.
    """

    time: float
    path: Path
    index: int

    def load(self) -> dict[str, np.ndarray]:
        """``points`` (N, 3) and every point-data array of the frame (DamagedFile if unreadable)."""
        try:
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
                mesh = meshio.read(self.path, file_format="vtu")  # (meshio prints its own errors)
        except FileNotFoundError:
            raise DamagedFile(self.path, "listed in the frame collection but missing") from None
        except (Exception, SystemExit) as error:  # noqa: BLE001 - meshio's readers raise many kinds, and exit on an empty file
            raise DamagedFile(self.path, f"damaged frame ({type(error).__name__})") from None
        data = {"points": np.asarray(mesh.points), **{k: np.asarray(v) for k, v in mesh.point_data.items()}}
        missing = [name for name in FRAME_ARRAYS if name not in data]
        if missing or data["points"].ndim != 2:
            raise DamagedFile(self.path, f"not an rbcsph frame (no {', '.join(missing) or 'points'})")
        return data


def read_pvd(path) -> list[tuple[float, Path]]:
    """The (time, file) entries of a PVD collection, files relative to its folder made paths
    (DamagedFile if it cannot be read)."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
        entries = [(float(d.attrib["timestep"]), path.parent / d.attrib["file"]) for d in root.iter("DataSet")]
    except (ET.ParseError, KeyError, ValueError, UnicodeDecodeError) as error:
        raise DamagedFile(path, f"damaged frame collection ({type(error).__name__}: {error})") from None
    for _, file in entries:
        if _INDEX.search(file.name) is None or file.parent != path.parent:
            raise DamagedFile(path, f"lists {file.name!r}, not a frame of this folder")
    return entries


def read_frames(out_dir, kind: str = "particles") -> list[Frame]:
    """Frames of ``{kind}.pvd`` in ``out_dir`` in time order ([] when there is none)."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    path = Path(out_dir) / f"{kind}.pvd"
    if not path.exists():
        return []
    return [Frame(t, file, _frame_index(file)) for t, file in sorted(read_pvd(path), key=lambda e: e[0])]


def _frame_index(file: Path) -> int:
    match = _INDEX.search(Path(file).name)
    if match is None:
        raise ValueError(f"not a frame file name: {file}")
    return int(match.group(1))


def pvd_text(entries) -> bytes:
    """PVD XML for ``(time, file name)`` entries (times as exact reprs)."""
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]  # fmt: skip
    for time, name in entries:
        lines.append(f'    <DataSet timestep="{float(time)!r}" group="" part="0" file="{name}"/>')
    lines += ["  </Collection>", "</VTKFile>", ""]
    return "\n".join(lines).encode()


def _write_vtu(path: Path, mesh: meshio.Mesh) -> None:
    """meshio.write to a temporary file in the same folder, then rename (atomic)."""
    with atomic_path(path) as temporary:
        meshio.write(temporary, mesh, file_format="vtu")


def particle_mesh(state: dict, select: np.ndarray, time: float, plate=None) -> meshio.Mesh:
    """A meshio vertex mesh of the selected particles (see the module conventions).

    Parameters
    ----------
    state : dict of array
        Creation-order arrays ``position``, ``velocity``, ``density``,
        ``pressure``, ``temperature``, ``entropy``, ``mass``, ``kind``, ``identity``.
    select : (N,) bool array
    time : float
    plate : (N,) int array, optional
        Written as ``plate`` point data (walls).
    """
    position, velocity = state["position"][select], state["velocity"][select]
    count, dim = position.shape
    points = np.zeros((count, 3))
    points[:, :dim] = position  # 2-D (x, z) -> VTK (x, y, 0)
    vectors = np.zeros((count, 3))
    vectors[:, :dim] = velocity
    mass = state["mass"][select]
    point_data = {
        "velocity": vectors,
        "speed": np.sqrt(np.sum(velocity * velocity, axis=1)),
        "temperature": state["temperature"][select],
        "density": state["density"][select],
        "pressure": state["pressure"][select],
        "specific_entropy": np.divide(state["entropy"][select], mass, out=np.zeros(count), where=mass != 0),
        "kind": state["kind"][select].astype(np.int32),
        "identity": state["identity"][select].astype(np.int32),
    }
    if plate is not None:
        point_data["plate"] = np.asarray(plate)[select].astype(np.int32)
    cells = [meshio.CellBlock("vertex", np.arange(count, dtype=np.int64).reshape(-1, 1))]
    return meshio.Mesh(points, cells, point_data=point_data, field_data={"TimeValue": np.array([float(time)])})


def write_state_frame(solver, path) -> Path:
    """Every particle of the solver's current state as one ``.vtu`` file (a failed run's last state)."""
    state = {name: solver.get(name) for name in ParticleWriter.NAMES}
    path = Path(path)
    _write_vtu(path, particle_mesh(state, np.ones(state["kind"].size, dtype=bool), solver.time))
    return path


class ParticleWriter:
    """Writes one particle frame per call (a scheduled action of a run).

    Parameters
    ----------
    directory : path, optional
        Output folder; None uses ``simulation.output`` at the first call.
    write_walls : bool
        Also write the wall particles (``walls_{k:05d}.vtu``, ``walls.pvd``).

    Examples
    --------
    >>> writer = ParticleWriter(sim.output, write_walls=True)
    >>> writer(sim)  # doctest: +SKIP
    """

    NAMES = ("position", "velocity", "density", "pressure", "temperature", "entropy", "mass", "kind", "identity")

    def __init__(self, directory=None, write_walls: bool = True):
        self.directory = Path(directory) if directory is not None else None
        self.write_walls = write_walls
        self._entries: dict[str, list[tuple[float, str]]] | None = None  # read from disk on the first call

    def __repr__(self):
        return f"ParticleWriter({str(self.directory)!r}, write_walls={self.write_walls})"

    def _kinds(self) -> tuple[str, ...]:
        return KINDS if self.write_walls else KINDS[:1]

    def _load_entries(self) -> None:
        self._entries = {}
        for kind in self._kinds():
            pvd = self.directory / f"{kind}.pvd"
            entries = read_pvd(pvd) if pvd.exists() else []
            self._entries[kind] = sorted((t, file.name) for t, file in entries)

    def __call__(self, simulation) -> Path:
        """Write the current state as the next frame; returns the particles ``.vtu``."""
        if self.directory is None:
            self.directory = Path(simulation.output)
        self.directory.mkdir(parents=True, exist_ok=True)
        if self._entries is None:
            self._load_entries()
        solver = simulation.solver
        time = float(solver.time)
        index = self._drop_from(time)
        state = {name: solver.get(name) for name in self.NAMES}
        fluid = state["kind"] == FLUID
        plate = getattr(simulation, "plate", None)
        selections = {"particles": (fluid, None), "walls": (~fluid, plate)}
        written = {}
        for kind in self._kinds():
            select, extra = selections[kind]
            name = f"{kind}_{index:05d}.vtu"
            _write_vtu(self.directory / name, particle_mesh(state, select, time, extra))
            written[kind] = name
        # Collections last, so that they only ever list complete frames.
        for kind, name in written.items():
            self._entries[kind].append((time, name))
            atomic_write_bytes(self.directory / f"{kind}.pvd", pvd_text(self._entries[kind]))
        return self.directory / written["particles"]

    def _drop_from(self, time: float) -> int:
        """Forget frames at times >= ``time`` (a resumed run rewrites them); the next frame number."""
        cutoff = time - _TIME_TOLERANCE * max(abs(time), 1e-300)
        last = -1
        for kind, entries in self._entries.items():
            kept = [e for e in entries if e[0] < cutoff]  # entries are in time order
            if len(kept) < len(entries):
                # Collection first, then the files: it never lists a missing file.
                atomic_write_bytes(self.directory / f"{kind}.pvd", pvd_text(kept))
                for _, name in entries[len(kept):]:
                    (self.directory / name).unlink(missing_ok=True)
            self._entries[kind] = kept
            last = max([last] + [_frame_index(Path(name)) for _, name in kept])
        return last + 1
