"""Cell-list neighbour search against brute force (2-D and 3-D, with and
without periodic wrap, particles exactly on cell faces)."""

import numpy as np
import pytest

import rbcsph.config.runtime
from rbcsph.setup.lattice import jitter, periodic_lattice
from rbcsph.sph.inspection import CellListProbe
from rbcsph.sph.cell_list import X_SUBDIVISION, CellList
from rbcsph.sph.particles import ParticleSet, storage_length

COUNT = 600
SUPPORT = 0.29  # not a multiple of any lattice spacing used below


def brute_force_signatures(position, lower, upper, periodic, support):
    """(count, sum j, sum j^2) of the neighbours of each particle, by all pairs."""
    length = np.asarray(upper) - np.asarray(lower)
    r = position[:, None, :] - position[None, :, :]
    for axis, wrap in enumerate(periodic):
        if wrap:
            r[..., axis] -= length[axis] * np.floor(r[..., axis] / length[axis] + 0.5)
    within = np.einsum("ijk,ijk->ij", r, r) < support * support
    j = np.arange(len(position), dtype=np.float64)
    return np.stack([within.sum(axis=1), within @ j, within @ (j * j)], axis=1)


def arrangements(dim, lower, upper, periodic, cell_size, seed):
    """Random, jittered-lattice, on-cell-face and partly-outside particle sets of COUNT particles."""
    rng = np.random.default_rng(seed)
    lower, upper = np.asarray(lower), np.asarray(upper)
    yield "random", lower + rng.random((COUNT, dim)) * (upper - lower)
    lattice, _ = periodic_lattice("square" if dim == 2 else "cubic", [int(np.ceil(COUNT ** (1 / dim)))] * dim, 0.1)
    lattice = lower + jitter(lattice, 0.03, seed)[:COUNT] % (upper - lower)
    yield "jittered", lattice
    faces = lower + rng.random((COUNT, dim)) * (upper - lower)
    # Put every coordinate of half the particles exactly on a cell face.
    n_faces = np.floor((upper - lower) / cell_size).astype(int)
    pick = rng.integers(0, n_faces + 1, size=(COUNT // 2, dim))
    faces[: COUNT // 2] = np.minimum(lower + pick * cell_size, np.nextafter(upper, lower))
    yield "faces", faces
    # Up to 0.9 support beyond the faces of the non-periodic axes (a wall layer or
    # an escaping particle): binned into the boundary cells.
    outside = lower + rng.random((COUNT, dim)) * (upper - lower)
    closed = ~np.asarray(periodic)
    if closed.any():
        spread = (upper - lower) + 1.8 * SUPPORT
        outside[:, closed] = (lower - 0.9 * SUPPORT + rng.random((COUNT, dim)) * spread)[:, closed]
        yield "outside", outside


CONFIGURATIONS = [
    (2, (0.0, 0.0), (1.0, 0.9), (False, False)),
    (2, (-0.5, 0.0), (0.5, 1.1), (True, False)),
    (2, (0.0, 0.0), (1.0, 1.0), (True, True)),
    (3, (0.0, 0.0, 0.0), (1.0, 0.95, 0.9), (False, False, False)),
    (3, (0.0, 0.0, 0.0), (1.0, 0.9, 1.2), (True, True, False)),
]


@pytest.fixture(autouse=True)
def parallel_loops(monkeypatch):
    """Parallel loops (and pairs-once stripes) although these sets are small (see
    runtime.PARALLEL_MIN_PARTICLES): the test session's runtime has several threads."""
    monkeypatch.setattr(rbcsph.config.runtime, "PARALLEL_MIN_PARTICLES", 0)


@pytest.mark.parametrize("x_subdivision", [1, X_SUBDIVISION])
@pytest.mark.parametrize("dim, lower, upper, periodic", CONFIGURATIONS)
def test_cell_list_equals_brute_force(dim, lower, upper, periodic, x_subdivision):
    particles = ParticleSet(dim, COUNT)
    cells = CellList(dim, lower, upper, periodic, SUPPORT, COUNT, x_subdivision)
    probe = CellListProbe(cells)
    assert cells.cell_size[0] * x_subdivision >= SUPPORT
    assert all(size >= SUPPORT for size in cells.cell_size[1:])
    for name, position in arrangements(dim, lower, upper, periodic, np.asarray(cells.cell_size), seed=dim):
        particles.set("position", position)
        particles.set("identity", np.arange(COUNT))
        cells.build(particles)
        sorted_position = particles.get("position")
        # The permutation is a permutation and carries the identity along.
        identity = particles.get("identity")
        assert np.array_equal(np.sort(identity), np.arange(COUNT))
        np.testing.assert_array_equal(sorted_position, position[identity])
        expected = brute_force_signatures(sorted_position, lower, upper, periodic, SUPPORT)
        got = probe.neighbour_signatures(particles)
        np.testing.assert_array_equal(got, expected, err_msg=f"row-range iterator, {name}")
        for pad in (1, 16):  # the branch-free scan, plain and padded past the row ranges
            got = probe.candidate_signatures(particles, pad)
            np.testing.assert_array_equal(got, expected, err_msg=f"candidate scan, pad {pad}, {name}")
        # Pairs once: i's side and the partners' sides add up to the neighbour set
        # without the self pair, with the support test and branch-free (padded).
        own = np.stack([np.ones(COUNT), np.arange(COUNT), np.arange(COUNT) ** 2.0], axis=1)
        for every, pad in ((False, 1), (True, 4)):
            got = probe.pair_once_signatures(particles, every, pad) + own
            np.testing.assert_array_equal(got, expected, err_msg=f"pairs once, every {every}, pad {pad}, {name}")
        counts, table = probe.neighbour_table(particles, 400)
        np.testing.assert_array_equal(counts, expected[:, 0], err_msg=f"cell scan, {name}")


def test_cells_are_in_order_and_reproducible():
    """Counting sort keeps creation order inside a cell: two builds agree bitwise."""
    particles = ParticleSet(2, COUNT)
    cells = CellList(2, (0.0, 0.0), (1.0, 1.0), (True, True), SUPPORT, COUNT)
    position = np.random.default_rng(5).random((COUNT, 2))
    orders = []
    for _ in range(2):
        particles.set("position", position)
        particles.set("identity", np.arange(COUNT))
        cells.build(particles)
        orders.append(particles.get("identity"))
    np.testing.assert_array_equal(orders[0], orders[1])
    start = cells.start.to_numpy()
    assert start[0] == 0 and start[-1] == COUNT and np.all(np.diff(start) >= 0)


def test_particle_fields_are_padded_apart():
    """The fields' allocated length is a multiple of 8 with an odd quotient, so that
    fields laid out one after another do not start at equal offsets modulo 4 KiB;
    the padding never shows: get and set see the particles only."""
    for count in (1, 8, 9, COUNT, 80_036, 256_000):
        length = storage_length(count)
        assert count <= length < count + 16 and length % 8 == 0 and (length // 8) % 2 == 1
        assert (8 * length) % 4096 != 0 and (4 * length) % 4096 != 0
    count = 608  # 76 x 8: padded to 616
    particles = ParticleSet(2, count)
    assert particles.temperature.shape == (616,) and particles.storage == 616
    particles.set("temperature", np.arange(count, dtype=float))
    particles.set("position", np.ones((count, 2)))
    np.testing.assert_array_equal(particles.get("temperature"), np.arange(count))
    assert particles.get("position").shape == (count, 2)
    assert not particles.temperature.to_numpy()[count:].any()  # the padding stays zero


def test_periodic_box_too_small_is_an_error():
    with pytest.raises(ValueError, match="three kernel supports"):
        CellList(2, (0.0, 0.0), (0.5, 1.0), (True, False), SUPPORT, 10)


def test_non_finite_positions_are_binned_not_fatal():
    """A NaN or infinite position (a blown-up run) is binned into an end cell: the
    build and the scans finish, and every finite particle keeps its exact neighbours."""
    lower, upper, periodic = (0.0, 0.0), (1.0, 0.9), (False, False)
    particles = ParticleSet(2, COUNT)
    cells = CellList(2, lower, upper, periodic, SUPPORT, COUNT)
    probe = CellListProbe(cells)
    position = np.random.default_rng(7).random((COUNT, 2)) * np.asarray(upper)
    position[3] = np.nan
    position[5] = (np.inf, -np.inf)
    position[8, 1] = np.nan
    particles.set("position", position)
    cells.build(particles)
    sorted_position = particles.get("position")
    with np.errstate(invalid="ignore"):
        expected = brute_force_signatures(sorted_position, lower, upper, periodic, SUPPORT)
    np.testing.assert_array_equal(probe.neighbour_signatures(particles), expected)
    np.testing.assert_array_equal(probe.candidate_signatures(particles, 4), expected)
    start = cells.start.to_numpy()
    assert start[-1] == COUNT and np.all(np.diff(start) >= 0)


def test_walls_carry_their_state_through_the_reordering():
    """Density, pressure, temperature, viscosity and conductivity are moved for wall
    particles (fixed values) and not for fluid ones (the density pass recomputes them)."""
    from rbcsph.sph.particles import FLUID, ISOTHERMAL_WALL

    particles = ParticleSet(2, COUNT)
    cells = CellList(2, (0.0, 0.0), (1.0, 1.0), (True, True), SUPPORT, COUNT)
    identity = np.arange(COUNT)
    kind = np.where(identity % 3 == 0, ISOTHERMAL_WALL, FLUID)
    particles.set("position", np.random.default_rng(11).random((COUNT, 2)))
    particles.set("identity", identity)
    particles.set("kind", kind)
    names = ("density", "pressure", "temperature", "viscosity", "conductivity")
    for offset, name in enumerate(names):
        particles.set(name, identity + 0.25 * offset)
    cells.build(particles)
    moved = particles.get("identity")
    assert not np.array_equal(moved, identity)  # the order did change
    walls = particles.get("kind") != FLUID
    np.testing.assert_array_equal(particles.get("kind"), kind[moved])
    for offset, name in enumerate(names):
        np.testing.assert_array_equal(particles.get(name)[walls], moved[walls] + 0.25 * offset, err_msg=name)


@pytest.mark.parametrize("dim", [2, 3])
def test_parallel_sort_gives_the_serial_order(dim):
    """The cell-list sort that other archs use (atomics, prefix sum, per-cell insertion sort)
    puts the particles in exactly the serial counting sort's order, so the GPU path's
    passes see the same neighbour order as the CPU's."""
    lower, upper = (0.0,) * dim, (1.0,) + (0.9,) * (dim - 1)
    periodic = (True,) + (False,) * (dim - 1)
    position = np.random.default_rng(dim).random((COUNT, dim)) * np.asarray(upper)
    orders = []
    for parallel in (False, True):
        particles = ParticleSet(dim, COUNT)
        particles.set("position", position)
        cells = CellList(dim, lower, upper, periodic, SUPPORT, COUNT, parallel_sort=parallel)
        cells.build(particles)
        orders.append((cells.order.to_numpy(), cells.start.to_numpy(), particles.get("position")))
    for serial, parallel in zip(*orders):
        np.testing.assert_array_equal(serial, parallel)
