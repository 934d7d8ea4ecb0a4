"""The Rayleigh-Benard cell: fluid lattice, plates and side walls (docs/physics.md §5).

Fluid fills [0, W] x [0, L] (x [0, D] in 3-D), gravity along -z (the last
axis). The plates are layers of fixed particles below z = 0 (T_hot) and above
z = L (T_cold), thick enough to fill the kernel support; with ``sides =
"walls"`` adiabatic no-slip walls of the same thickness close the horizontal
directions (the plates extend under them). Every wall continues the fluid
lattice, so that the fluid near a wall sees the same neighbourhood as inside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rbcsph.sph.particles import ADIABATIC_WALL, FLUID, ISOTHERMAL_WALL


@dataclass(frozen=True)
class CellGeometry:
    """Sizes of the cell and its lattice.

    Attributes
    ----------
    dim : int
    height : float
        L [m], plate to plate.
    widths : tuple of float
        Horizontal extents [m] (W, or W and D).
    periodic : bool
        Periodic horizontal boundaries (else adiabatic side walls).
    lattice : str
        "hexagonal"/"square" (2-D) or "bcc"/"cubic" (3-D).
    layers : tuple of int
        Fluid lattice planes along (x[, y], z).
    spacings : tuple of float
        Lattice plane spacings along (x[, y], z) [m]; the hexagonal and bcc
        lattices are stretched by less than 2 % to fit the cell exactly.
    wall_layers : tuple of int
        Planes of wall particles on the walls normal to each axis.
    """

    dim: int
    height: float
    widths: tuple
    periodic: bool
    lattice: str
    layers: tuple
    spacings: tuple
    wall_layers: tuple

    @property
    def spacing(self) -> float:
        """Mean particle spacing dr = (volume per particle)^(1/d) [m]."""
        return self.particle_volume ** (1.0 / self.dim)

    @property
    def particle_volume(self) -> float:
        """Volume per particle [m^d]: one particle per plane cell for every lattice."""
        return float(np.prod(self.spacings))

    @property
    def plate_area(self) -> float:
        """A [m^(d-1)]: plate area, per unit depth in 2-D."""
        return float(np.prod(self.widths))

    @property
    def lower(self) -> tuple:
        """Lower corner of the box holding every particle (cell-list box)."""
        margin = (np.asarray(self.wall_layers) + 1) * np.asarray(self.spacings)
        corner = [0.0 if self.periodic else -margin[d] for d in range(self.dim - 1)]
        return (*corner, -margin[-1])

    @property
    def upper(self) -> tuple:
        margin = (np.asarray(self.wall_layers) + 1) * np.asarray(self.spacings)
        corner = [self.widths[d] + (0.0 if self.periodic else margin[d]) for d in range(self.dim - 1)]
        return (*corner, self.height + margin[-1])

    def wall_surfaces(self) -> tuple:
        """(axis, coordinate, side) of the plates' and side walls' surfaces (side +1: the
        fluid lies at larger coordinates)."""
        surfaces = [(self.dim - 1, 0.0, 1.0), (self.dim - 1, self.height, -1.0)]
        if not self.periodic:
            for d, width in enumerate(self.widths):
                surfaces += [(d, 0.0, 1.0), (d, float(width), -1.0)]
        return tuple(surfaces)


def make_geometry(dim, height, aspect_ratios, periodic, particles_per_height, lattice, support, wall_layers=0):
    """Lay a lattice of mean spacing L / particles_per_height into the cell.

    Spacings are ideal lattice spacings stretched (by < 2 % for reasonable
    resolutions) so that a whole number of planes fits each extent; the
    hexagonal lattice has rows a sqrt(3)/2 apart, the bcc lattice planes a/2
    apart with alternate planes shifted by half a cell. ``wall_layers = 0``
    chooses, per axis, the fewest planes whose thickness covers the support
    2h; a positive value is used on every wall.
    """
    widths = tuple(float(a) * height for a in aspect_ratios)
    nominal = height / particles_per_height
    if lattice in ("square", "cubic"):
        ideal = [nominal] * dim
    elif lattice == "hexagonal" and dim == 2:
        a = nominal * math.sqrt(2.0 / math.sqrt(3.0))  # area per particle = nominal^2
        ideal = [a, a * math.sqrt(3.0) / 2.0]
    elif lattice == "bcc" and dim == 3:
        a = nominal * 2.0 ** (1.0 / 3.0)  # volume per particle a^3/2 = nominal^3
        ideal = [a, a, a / 2.0]
    else:
        raise ValueError(f"lattice {lattice!r} is not available in {dim}-D")
    extents = (*widths, float(height))
    layers = tuple(max(1, round(extent / spacing)) for extent, spacing in zip(extents, ideal))
    spacings = tuple(extent / n for extent, n in zip(extents, layers))
    if wall_layers > 0:
        walls = (int(wall_layers),) * dim
    else:
        walls = tuple(math.ceil(support / spacing - 1e-9) for spacing in spacings)
    return CellGeometry(dim, float(height), widths, bool(periodic), lattice, layers, spacings, walls)


def _plane_offsets(geometry: CellGeometry, plane: np.ndarray) -> np.ndarray:
    """Horizontal shift of each z plane (hexagonal rows and bcc planes alternate)."""
    shift = np.zeros((plane.size, geometry.dim - 1))
    if geometry.lattice in ("hexagonal", "bcc"):
        odd = (plane % 2) == 1
        shift[odd] = 0.5 * np.asarray(geometry.spacings[:-1])
    return shift


def lattice_points(geometry: CellGeometry):
    """All particle positions and kinds (fluid, plates, side walls).

    Returns
    -------
    position : (N, d) array
    kind : (N,) int array
    plate : (N,) int array, -1 bottom plate, +1 top plate, 0 otherwise
    wall : dict of arrays ``wall_axis``, ``wall_surface``, ``wall_side``: for each
        wall particle the wall it belongs to (normal axis, surface coordinate,
        +1 if the fluid is on the positive side), for the image factor of
        :meth:`rbcsph.physics.pair_terms.PairTerms.wall_factor`; zeros for fluid particles.
    """
    dim = geometry.dim
    spacings = np.asarray(geometry.spacings)
    walls = geometry.wall_layers
    # Index ranges per axis: fluid planes 0..n-1, plus wall planes around.
    ranges = []
    for d in range(dim - 1):
        n = geometry.layers[d]
        ranges.append(np.arange(n) if geometry.periodic else np.arange(-walls[d], n + walls[d]))
    ranges.append(np.arange(-walls[-1], geometry.layers[-1] + walls[-1]))
    grids = np.meshgrid(*ranges, indexing="ij")
    index = np.stack([g.ravel() for g in grids], axis=1)
    plane = index[:, -1]
    position = (index + 0.5) * spacings
    position[:, :-1] += _plane_offsets(geometry, plane) - 0.25 * spacings[:-1] * (geometry.lattice in ("hexagonal", "bcc"))
    below = plane < 0
    above = plane >= geometry.layers[-1]
    outside = np.zeros(len(index), dtype=bool)
    for d in range(dim - 1):
        outside |= (index[:, d] < 0) | (index[:, d] >= geometry.layers[d])
    kind = np.full(len(index), FLUID, dtype=np.int32)
    kind[outside] = ADIABATIC_WALL
    kind[below | above] = ISOTHERMAL_WALL  # plates extend under the side walls
    plate = np.where(below, -1, np.where(above, 1, 0)).astype(np.int32)
    return position, kind, plate, _wall_normals(geometry, index, kind, plate)


def _wall_normals(geometry: CellGeometry, index: np.ndarray, kind: np.ndarray, plate: np.ndarray) -> dict:
    """Which wall surface each wall particle images: plates take the z normal
    (also under the side walls); side-wall particles the horizontal axis in which
    they lie deepest."""
    dim, count = geometry.dim, len(kind)
    axis = np.zeros(count, dtype=np.int32)
    surface = np.zeros(count)
    side = np.zeros(count)
    depth = np.zeros((count, dim - 1))
    for d in range(dim - 1):
        n = geometry.layers[d]
        depth[:, d] = np.maximum(-index[:, d], index[:, d] - (n - 1))  # planes beyond the fluid
    side_wall = (kind == ADIABATIC_WALL)
    deepest = np.argmax(depth, axis=1)
    for d in range(dim - 1):
        mine = side_wall & (deepest == d)
        low = mine & (index[:, d] < 0)
        high = mine & (index[:, d] >= geometry.layers[d])
        axis[mine] = d
        surface[high] = geometry.widths[d]
        side[low], side[high] = 1.0, -1.0
    plates = plate != 0
    axis[plates] = dim - 1
    surface[plate > 0] = geometry.height
    side[plate < 0], side[plate > 0] = 1.0, -1.0
    return {"wall_axis": axis, "wall_surface": surface, "wall_side": side}
