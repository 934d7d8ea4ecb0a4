"""Cell lists (grid hashing) for the SPH pair loops.

Particles are binned into cells of edge >= the kernel support (>= support/k
along x, see below) with a counting sort (count, exclusive prefix sum,
scatter) and the particle arrays are then permuted into cell order, so that the particles of cell c are the contiguous
index range [start[c], start[c+1]). Cell ids are row-major with x fastest, so
the x-neighbouring cells of a row form one contiguous range (docs/performance.md, "Cell order and contiguous row ranges")   [and delete the continuation "A.3, E.3)." at the start of the next line]
A.3, E.3). Cells are a fraction 1/k of the support along x (x_subdivision),
which narrows each row range from 3 to (2k+1)/k supports. There is no
per-particle neighbour capacity that could overflow.

The passes visit pairs in one of two ways: gather (``for_each_neighbour``,
``for_each_candidate``: each particle sums over its own neighbours, so every pair
is evaluated twice, once from each side, and the loop over particles can run in
parallel without atomics), or once (``for_each_pair_once``: each pair from the
particle that has the other in the forward half of its stencil, both particles
written; in parallel only through ``for_each_particle_in_stripes``), which halves
the pair evaluations.

The sort runs serially in one kernel: it costs well under a millisecond at
80k particles and keeps the order inside a cell, hence every pair sum,
independent of the thread count (docs/performance.md, "Atomics and a serial cell sort"). (With one thread every
loop is serialized and compiled differently: equal to round-off, not bitwise.)
"""


import math

import numpy as np
import taichi as ti

from rbcsph.config.runtime import device_path, serial_loops
from rbcsph.sph.cell_sort import SCAN_BLOCK, CellSort


@ti.func
def particle_index(i):
    """The default ``load`` of the neighbour loops: pair functions receive indices."""
    return i


#: Default CellList x_subdivision (measured in docs/performance.md, "How the design was reached").
X_SUBDIVISION = 4

#: Pairs-once passes run in stripes of cell layers along the last axis, half of
#: them at a time (see CellList.for_each_particle_in_stripes): at most this many
#: stripes per half, for balance between threads.
STRIPES_PER_PHASE = 8
STRIPE_SLOT = 1024


@ti.data_oriented
class CellList(CellSort):
    """Uniform cell grid over an axis-aligned box.

    Parameters
    ----------
    dim : int
        2 or 3.
    lower, upper : sequence of float
        The box [m]. On periodic axes this is the period; on the others every
        particle must lie inside (positions outside are binned into the
        nearest boundary cell, which is only correct for particles less than
        one support radius outside).
    periodic : sequence of bool
    support : float
        Kernel support radius 2h [m]; cells are at least this large along y (and z).
    capacity : int
        Number of particles.
    x_subdivision : int
        Cells along x are at least support / x_subdivision wide and the stencil
        reaches x_subdivision cells either side: still one contiguous index
        range per row, but (2k+1)/k instead of 3 supports wide, so fewer
        candidates outside the support (the passes cost per candidate).
    """

    def __init__(self, dim, lower, upper, periodic, support, capacity, x_subdivision=X_SUBDIVISION,
                 parallel_sort: bool | None = None):  # fmt: skip
        if dim not in (2, 3):
            raise ValueError(f"cell lists support dim 2 or 3, got {dim}")
        self.dim = dim
        self.lower = tuple(float(v) for v in lower)
        self.upper = tuple(float(v) for v in upper)
        self.periodic = tuple(bool(p) for p in periodic)
        self.length = tuple(u - l for l, u in zip(self.lower, self.upper))
        if any(length <= 0 for length in self.length):
            raise ValueError(f"empty box: lower={self.lower}, upper={self.upper}")
        self.support = float(support)
        self.cells = tuple(max(1, math.floor(length / self.support)) for length in self.length)
        for axis, (n, p) in enumerate(zip(self.cells, self.periodic)):
            if p and n < 3:
                raise ValueError(
                    f"periodic axis {axis} is {self.length[axis]:.4g} m long, less than three "
                    f"kernel supports ({3 * self.support:.4g} m): make the box wider or h smaller"
                )
        self.x_reach = int(x_subdivision)
        if self.x_reach < 1:
            raise ValueError(f"x_subdivision must be >= 1, got {x_subdivision}")
        # Along x, cells of >= support / k: a periodic x then has >= 3k >= 2k + 1 cells,
        # so the stencil never meets itself across the seam.
        self.cells = (max(1, math.floor(self.length[0] * self.x_reach / self.support)),) + self.cells[1:]
        self.cell_size = tuple(length / n for length, n in zip(self.length, self.cells))
        self._cell_reach = [(-self.x_reach, self.x_reach + 1)] + [(-1, 2)] * (dim - 1)  # for neighbour_table
        self.cell_count = int(np.prod(self.cells))
        self.capacity = capacity
        self.serial_loops = serial_loops(capacity)  # one CPU thread or few particles: no thread-pool dispatch
        # Stripes of whole cell layers along the last (slowest) axis; an even number,
        # each at least one layer thick, or a single stripe (see for_each_particle_in_stripes).
        self.layers = self.cells[-1]
        self.stripes = 1 if self.layers < 2 else 2 * min(STRIPES_PER_PHASE, self.layers // 2)
        self.phases = min(self.stripes, 2)
        # The forward half of a cell's stencil (for_each_pair_once): the own row and
        # the rows after it, each in (periodic x) two parts, entry 0 the own row's part 0.
        self.forward_rows = (3 ** (dim - 1) + 1) // 2
        self.row_parts = 2 if self.periodic[0] else 1
        self.stencil_entries = entries = self.forward_rows * self.row_parts
        self.Stencil = ti.types.struct(begin=ti.types.vector(entries, ti.i32), end=ti.types.vector(entries, ti.i32),
                                       limit=ti.types.vector(entries, ti.i32),
                                       shift=ti.types.matrix(entries, dim, float))  # fmt: skip
        self.start = ti.field(ti.i32, self.cell_count + 1)
        self.fill = ti.field(ti.i32, self.cell_count)
        self.cell_of_particle = ti.field(ti.i32, capacity)
        self.order = ti.field(ti.i32, capacity)
        # The sort: serial on the CPU (a few threads gain nothing there), parallel elsewhere
        # (a GPU's single thread would serialise the whole step); both give the same order.
        if parallel_sort is None:
            parallel_sort = device_path()
        self.parallel_sort = bool(parallel_sort)
        self.scan_blocks = -(-self.cell_count // SCAN_BLOCK)
        self.block_start = ti.field(ti.i32, self.scan_blocks + 1) if self.parallel_sort else None

    def __repr__(self):
        return f"CellList(cells={self.cells}, cell_size={self.cell_size}, periodic={self.periodic})"

    # -- geometry helpers (Taichi scope) ----------------------------------------
    @ti.func
    def cell_coordinates(self, x):
        c = ti.Vector.zero(ti.i32, self.dim)
        for d in ti.static(range(self.dim)):
            # Clamped as a float, before the cast: a NaN or infinite coordinate (a
            # blown-up run) then lands in an end cell instead of an arbitrary index
            # (float-to-int of NaN is undefined), so the step finishes and the
            # health check can report it.
            q = ti.floor((x[d] - self.lower[d]) / self.cell_size[d])
            c[d] = ti.cast(ti.min(ti.max(q, 0.0), self.cells[d] - 1.0), ti.i32)
        return c

    @ti.func
    def linear_index(self, c):
        index = c[self.dim - 1]
        for d in ti.static(range(self.dim - 2, -1, -1)):
            index = index * self.cells[d] + c[d]
        return index

    @ti.func
    def minimum_image(self, r):
        """Separation vector with the periodic wrap applied on periodic axes."""
        for d in ti.static(range(self.dim)):
            if ti.static(self.periodic[d]):
                r[d] -= self.length[d] * ti.floor(r[d] / self.length[d] + 0.5)
        return r

    @ti.func
    def wrap(self, x):
        """Position mapped back into the box on periodic axes."""
        for d in ti.static(range(self.dim)):
            if ti.static(self.periodic[d]):
                x[d] = self.lower[d] + (x[d] - self.lower[d]) - self.length[d] * ti.floor(
                    (x[d] - self.lower[d]) / self.length[d]
                )
        return x

    # -- build --------------------------------------------------------------------
    def build(self, particles) -> None:
        """Bin ``particles`` and permute their fields into cell order."""
        self._sort(particles.position)
        particles.permute(self.order)

    def rebin(self, particles) -> None:
        """Bin ``particles`` without permuting them (a checkpoint's, already in its own order)."""
        self._sort(particles.position)

    # -- pairs-once passes in stripes ---------------------------------------------------
    @ti.func
    def stripe_cells(self, stripe):
        """Cell range [first, last) of stripe ``stripe``."""
        layer_cells = self.cell_count // self.layers
        first = stripe * self.layers // self.stripes
        last = (stripe + 1) * self.layers // self.stripes
        return first * layer_cells, last * layer_cells

    @ti.func
    def stripe_range(self, stripe):
        """Particle index range [begin, end) of stripe ``stripe`` (valid after :meth:`build`)."""
        first, last = self.stripe_cells(stripe)
        return self.start[first], self.start[last]

    @ti.func
    def for_each_particle_in_stripes(self, body: ti.template(), finish: ti.template(), context: ti.template(),
                                     phase):
        """Call ``body(i, stencil, context)`` for every particle of the stripes of phase ``phase``
        (0 or 1; :attr:`phases` of them, one kernel launch each, in order), in parallel
        where that is safe for a pairs-once pass (:meth:`for_each_pair_once`): a
        particle writes to partners in its own cell layer and the next one up, so the
        stripes of layers run in two phases, the even stripes and then the odd ones;
        in one phase no two stripes write to the same particle (each is at least one
        layer thick, and their number is even, so across a periodic seam the last
        stripe meets the first in the other phase). Inside a stripe the particles run
        in order, and the stripes do not depend on the number of threads, so neither
        do the sums. Call from a kernel's top level (the loop here is the kernel's
        parallel loop). ``stencil`` is the forward half of the particle's cell stencil
        (:meth:`forward_stencil`), for :meth:`for_each_pair_once`: the stripes run cell
        by cell, and the row ranges are found once per cell instead of once per particle.

        ``finish(i, context)`` is called once for every particle, as soon as its sums
        are complete: in the last phase, after an odd stripe has run, for its own
        particles and for those of the even stripe above it (which ran in phase 0 and
        gets from below only from this one). The stripe's data are then still in
        cache, and a pass needs no loop of its own to finish. ``finish`` must not
        write what ``body`` reads.
        """
        # Taichi's CPU backend splits a parallel range into one block per thread,
        # but no block shorter than 512 iterations (seen in the generated code;
        # block_dim is ignored): over range(stripes) one thread took them all.
        # One stripe every STRIPE_SLOT iterations spreads them over the threads.
        ti.loop_config(serialize=self.serial_loops)
        for slot in range((self.stripes - phase + 1) // 2 * STRIPE_SLOT):
            if slot % STRIPE_SLOT == 0:
                stripe = 2 * (slot // STRIPE_SLOT) + phase
                first_cell, last_cell = self.stripe_cells(stripe)
                begin, end = self.start[first_cell], self.start[last_cell]
                for cell in range(first_cell, last_cell):
                    stencil = self.forward_stencil(cell)  # once per cell, not per particle
                    for i in range(self.start[cell], self.start[cell + 1]):
                        body(i, stencil, context)
                if phase == self.phases - 1:
                    # This stripe, then (two phases) the one above: one loop, so that
                    # ``finish`` is compiled once (compile time: docs/performance.md,
                    # "Compile-time constants and the offline cache").
                    above_begin, above_end = end, end
                    if ti.static(self.phases == 2):
                        above_begin, above_end = self.stripe_range((stripe + 1) % self.stripes)
                    own = end - begin
                    for k in range(own + above_end - above_begin):
                        finish(ti.select(k < own, begin + k, above_begin + k - own), context)

    # -- the one neighbour loop -------------------------------------------------
    @ti.func
    def _scan_range(self, i, a, xi, begin, end, position: ti.template(), pair: ti.template(), acc: ti.template(),
                    every: ti.template(), pad: ti.template(), limit, partner: ti.template(), load: ti.template()):
        # ``xi`` already carries the periodic image shift of this range, so the
        # inner loop needs no minimum-image arithmetic. A padded scan runs on past
        # ``end`` up to a multiple of ``pad`` candidates, but not past ``limit``,
        # the end of the row: the cells after the stencil's in the same row are
        # beyond the support, so they add exactly zero.
        stop = end
        if ti.static(every and pad > 1):
            stop = ti.min(begin + (end - begin + pad - 1) // pad * pad, limit)
        for j in range(begin, stop):
            r_ij = xi - position[j]
            r2 = r_ij.norm_sqr()
            if ti.static(every):
                self._visit(a, j, r_ij, r2, pair, acc, partner, load)
            elif r2 < self.support * self.support:
                self._visit(a, j, r_ij, r2, pair, acc, partner, load)

    @ti.func
    def _visit(self, a, j, r_ij, r2, pair: ti.template(), acc: ti.template(), partner: ti.template(),
               load: ti.template()):
        b = load(j)
        pair(a, b, r_ij, r2, acc)
        if ti.static(len(partner) > 0):
            # The same pair function seen from j: LLVM shares what the two calls
            # have in common (the sqrt, W', the reciprocals), so a pair costs
            # about 1.5 one-sided evaluations instead of 2.
            acc_j = ti.Vector.zero(float, ti.static(len(partner)))
            pair(b, a, -r_ij, r2, acc_j)
            for k in ti.static(range(len(partner))):
                partner[k][j] = partner[k][j] + acc_j[k]  # not +=: no atomic (stripes)

    @ti.func
    def for_each_neighbour(self, i, position: ti.template(), pair: ti.template(), acc: ti.template(),
                           load: ti.template() = particle_index):
        """Call ``pair(load(i), load(j), r_ij, r2, acc)`` for every j within the support
        of i (including j == i, with r2 == 0); r_ij = x_i - x_j with the periodic wrap.
        Gather only: ``pair`` must write to ``acc`` (a local passed by reference)
        and never to particle j. ``load`` (default :func:`particle_index`: the index)
        gives what the pair function needs of a particle; i's is loaded once, before
        the scan, so that LLVM holds it in registers.

        Valid only after :meth:`build` (particles in cell order).
        """
        self._for_each(i, position, pair, acc, False, 1, load)

    @ti.func
    def for_each_candidate(self, i, position: ti.template(), pair: ti.template(), acc: ti.template(),
                           pad: ti.template() = 1, load: ti.template() = particle_index):
        """As :meth:`for_each_neighbour`, but ``pair`` is called for every particle
        of the cell stencil, also beyond the support (r2 >= support^2), and must
        add exactly zero there (the kernel functions are zero there).

        Without the support test, a branch-free ``pair`` lets LLVM vectorise the
        inner loop: about 3x fewer pairs are inside the support than in the
        stencil, but an unpredictable branch per candidate costs more
        (docs/performance.md, "Vectorisation of the pair loops").
        """
        self._for_each(i, position, pair, acc, True, pad, load)

    @ti.func
    def for_each_pair_once(self, i, stencil, position: ti.template(), pair: ti.template(), acc: ti.template(),
                           partner: ti.template(), every: ti.template() = False, pad: ti.template() = 1,
                           load: ti.template() = particle_index):
        """Visit each unordered pair {i, j} of the stencil once, from
        the particle that has the other in the forward half of its stencil (the rest of
        its own row range after i, then the rows above). ``stencil`` is that half of
        i's cell (:meth:`forward_stencil`, as :meth:`for_each_particle_in_stripes` passes
        it). ``pair(a, b, r_ij, r2, acc)``
        (a = load(i), b = load(j), as in :meth:`for_each_neighbour`) gives i's side into
        ``acc``; ``pair(b, a, -r_ij, r2, acc_j)`` gives j's side, which is added to
        ``partner[k][j]`` (one scalar field per component of acc).
        The self pair j == i is not visited. ``every`` True: every stencil candidate,
        as :meth:`for_each_candidate` (``pair`` must give zero beyond the support).

        Each pair is evaluated once instead of twice (once per particle, as the gather
        loops do), but j is written to: the loop over i must be serial, or run
        through :meth:`for_each_particle_in_stripes`. With those writes in the loop,
        LLVM cannot keep i's values in registers itself (they might alias), hence
        ``load``: the pair loop vectorises only if ``pair`` reads nothing of i but ``a``.
        """
        a = load(i)
        xi = position[i]
        # A runtime loop over the rows: the pair code is compiled once per pass.
        for k in range(self.stencil_entries):
            begin = stencil.begin[k]
            if k == 0:
                begin = i + 1  # the own row: only the candidates after i
            image = xi  # x_i shifted by the period where the row wraps
            for d in ti.static(range(self.dim)):
                image[d] = xi[d] + stencil.shift[k, d]
            self._scan_range(i, a, image, begin, stencil.end[k], position, pair, acc, every, pad, stencil.limit[k],
                             partner, load)  # fmt: skip

    @ti.func
    def forward_stencil(self, cell):
        """The forward half of cell ``cell``'s stencil, for :meth:`for_each_pair_once`: per
        row part, the particle range [begin, end), the end of the row's particles and
        the periodic shift of x_i. Entry 0 is the own row inside the box (the visit
        starts it after i); the own row's part across a periodic x seam is kept only
        to the right (the cells to the left see this one across the seam on their
        right); rows outside the box are empty."""
        ci = ti.Vector.zero(ti.i32, self.dim)
        rest = cell
        for d in ti.static(range(self.dim)):
            ci[d] = rest % self.cells[d]
            rest //= self.cells[d]
        stencil = self.Stencil(begin=ti.Vector.zero(ti.i32, self.stencil_entries),
                               end=ti.Vector.zero(ti.i32, self.stencil_entries),
                               limit=ti.Vector.zero(ti.i32, self.stencil_entries),
                               shift=ti.Matrix.zero(float, self.stencil_entries, self.dim))  # fmt: skip
        own_row = (3 ** (self.dim - 1) - 1) // 2  # the row code of offsets (0, 0)
        # Runtime loops: static ones would unroll this 4 times in 2-D, 10 times in 3-D,
        # and lengthen the compile (docs/performance.md, "Compile-time constants ...").
        for r in range(self.forward_rows):
            row, shift, valid = self._stencil_row(ci, ti.Vector.zero(float, self.dim), own_row + r)
            if valid:
                for part in range(self.row_parts):
                    begin, end, limit, image = self._row_part(ci[0], row, shift, part)
                    if r == 0 and part == 1 and ci[0] - self.x_reach < 0:
                        end = begin
                    k = r * self.row_parts + part
                    stencil.begin[k] = begin
                    stencil.end[k] = end
                    stencil.limit[k] = limit
                    for d in ti.static(range(self.dim)):
                        stencil.shift[k, d] = image[d]
        return stencil

    @ti.func
    def _for_each(self, i, position: ti.template(), pair: ti.template(), acc: ti.template(), every: ti.template(),
                  pad: ti.template(), load: ti.template()):
        # Gather only: the pairs-once visit scans the cell stencils of forward_stencil.
        a = load(i)
        xi = position[i]
        ci = self.cell_coordinates(xi)
        # Runtime loops over rows and row parts, not ti.static ones: the pair code
        # is then compiled once per pass instead of once per row and part
        # (18 times in 3-D), which dominated the compile time.
        for row_code in range(3 ** (self.dim - 1)):
            row, shifted, valid = self._stencil_row(ci, xi, row_code)
            if valid:
                for part in range(self.row_parts):
                    begin, end, limit, image = self._row_part(ci[0], row, shifted, part)
                    self._scan_range(i, a, image, begin, end, position, pair, acc, every, pad, limit, (), load)

    @ti.func
    def _stencil_row(self, ci, xi, row_code):
        """Cell coordinates of stencil row ``row_code`` (base-3 digits: offsets -1..1
        along y, z), x_i shifted by the period where the row wraps (given x_i = 0:
        the shift), and whether the row lies inside the box."""
        row = ci
        shifted = xi
        valid = True
        code = row_code
        for d in ti.static(range(1, self.dim)):
            c = ci[d] + code % 3 - 1
            code //= 3
            if ti.static(self.periodic[d]):
                if c < 0:
                    c += self.cells[d]
                    shifted[d] += self.length[d]
                elif c >= self.cells[d]:
                    c -= self.cells[d]
                    shifted[d] -= self.length[d]
            elif c < 0 or c >= self.cells[d]:
                valid = False
            row[d] = c
        return row, shifted, valid

    @ti.func
    def _row_part(self, cx, row, shifted, part):
        """Particle range [begin, end) of a stencil row, the end of the row's
        particles and the x_i image to use:
        part 0 the cells inside the box, part 1 those across a periodic x seam
        (empty if the stencil does not reach it). x is the fastest cell index,
        so cells lo..hi of a row are one index range."""
        nx = self.cells[0]
        lo = cx - self.x_reach
        hi = cx + self.x_reach
        first = ti.max(lo, 0)
        count = ti.min(hi, nx - 1) - first + 1
        image = shifted
        if part == 1:
            first = 0
            count = 0
            if lo < 0:
                first = lo + nx
                count = -lo
                image[0] += self.length[0]
            elif hi >= nx:
                count = hi - nx + 1
                image[0] -= self.length[0]
        row[0] = first
        cell = self.linear_index(row)
        return self.start[cell], self.start[cell + count], self.start[cell - first + nx], image
