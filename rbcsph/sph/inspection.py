"""Inspection of a cell list: exact fingerprints of the neighbour sets its scans visit.

For the tests (against brute force) and the benchmarks (neighbour counts); kept out
of :class:`rbcsph.sph.cell_list.CellList`, whose methods are the production scans.
"""

import numpy as np
import taichi as ti


@ti.data_oriented
class CellListProbe:
    """Neighbour signatures, counts and tables of ``cell_list`` (a built :class:`CellList`)."""

    def __init__(self, cell_list):
        self.cell_list = cell_list

    @ti.func
    def _collect_pair(self, i, j, r_ij, r2, acc: ti.template()):
        acc[0] += 1.0
        acc[1] += ti.cast(j, ti.f64)
        acc[2] += ti.cast(j, ti.f64) * ti.cast(j, ti.f64)

    @ti.kernel
    def _signatures(self, position: ti.template(), out: ti.types.ndarray()):
        for i in range(self.cell_list.capacity):
            acc = ti.Vector([0.0, 0.0, 0.0], ti.f64)
            self.cell_list.for_each_neighbour(i, position, self._collect_pair, acc)
            for k in ti.static(range(3)):
                out[i, k] = acc[k]

    def neighbour_signatures(self, particles) -> np.ndarray:
        """Per particle (count, sum of j, sum of j^2) over the neighbours that
        :meth:`CellList.for_each_neighbour` visits (self included): a cheap exact
        fingerprint of each neighbour set, for verification against brute force.
        """
        out = np.zeros((self.cell_list.capacity, 3), dtype=np.float64)
        self._signatures(particles.position, out)
        return out

    @ti.func
    def _collect_candidate(self, i, j, r_ij, r2, acc: ti.template()):
        inside = ti.select(r2 < self.cell_list.support * self.cell_list.support, 1.0, 0.0)
        acc[0] += inside
        acc[1] += inside * ti.cast(j, ti.f64)
        acc[2] += inside * ti.cast(j, ti.f64) * ti.cast(j, ti.f64)

    @ti.kernel
    def _candidate_signatures(self, position: ti.template(), out: ti.types.ndarray(), pad: ti.template()):
        for i in range(self.cell_list.capacity):
            acc = ti.Vector([0.0, 0.0, 0.0], ti.f64)
            self.cell_list.for_each_candidate(i, position, self._collect_candidate, acc, pad)
            for k in ti.static(range(3)):
                out[i, k] = acc[k]

    def candidate_signatures(self, particles, pad: int = 1) -> np.ndarray:
        """:meth:`neighbour_signatures` through :meth:`CellList.for_each_candidate` (scans
        padded to multiples of ``pad``), with a branch-free support test in the pair."""
        out = np.zeros((self.cell_list.capacity, 3), dtype=np.float64)
        self._candidate_signatures(particles.position, out, pad)
        return out

    @ti.func
    def _signature_visit(self, i, stencil, context: ti.template()):
        position, own, partner, every, pad = ti.static(context)
        acc = ti.Vector([0.0, 0.0, 0.0], ti.f64)
        if ti.static(every):
            self.cell_list.for_each_pair_once(i, stencil, position, self._collect_candidate, acc, partner, True, pad)
        else:
            self.cell_list.for_each_pair_once(i, stencil, position, self._collect_pair, acc, partner)
        for k in ti.static(range(3)):
            own[k][i] = acc[k]

    @ti.func
    def _signature_finish(self, i, context: ti.template()):
        own, partner = ti.static(context[1:3])
        for k in ti.static(range(3)):
            own[k][i] += partner[k][i]  # once, with the sums complete, or the signature is wrong
            partner[k][i] = 0.0

    @ti.kernel
    def _pair_once_signatures(self, context: ti.template(), phase: ti.i32):
        self.cell_list.for_each_particle_in_stripes(self._signature_visit, self._signature_finish, context, phase)

    def pair_once_signatures(self, particles, every: bool = False, pad: int = 1) -> np.ndarray:
        """:meth:`neighbour_signatures` through :meth:`CellList.for_each_pair_once` in stripes
        (:meth:`CellList.for_each_particle_in_stripes`): i's side of the pairs visited, plus the
        partners' sides added by the stripes' ``finish``; the self pair is not visited,
        so a neighbour signature is this plus (1, i, i^2)."""
        if not hasattr(self, "_signature_fields"):  # allocated once: new fields would recompile the kernel
            self._signature_fields = tuple(tuple(ti.field(ti.f64, self.cell_list.capacity) for _ in range(3)) for _ in range(2))
        own, partner = self._signature_fields
        for field in partner:  # own is assigned by the visit; the finish adds the partners' sides
            field.fill(0.0)
        for phase in range(self.cell_list.phases):
            self._pair_once_signatures((particles.position, own, partner, bool(every), int(pad)), phase)
        return np.stack([o.to_numpy() for o in own], axis=1)

    def neighbour_counts(self, particles) -> np.ndarray:
        """Number of particles within the support of each particle (self included)."""
        return self.neighbour_signatures(particles)[:, 0].astype(np.int64)

    @ti.kernel
    def _list(self, position: ti.template(), table: ti.types.ndarray(), counts: ti.types.ndarray()):
        for i in range(self.cell_list.capacity):
            xi = position[i]
            n = 0
            ci = self.cell_list.cell_coordinates(xi)
            # Straightforward cell-by-cell scan, independent of the row-range logic above.
            for offset in ti.grouped(ti.ndrange(*self.cell_list._cell_reach)):
                c = ci + offset
                valid = True
                for d in ti.static(range(self.cell_list.dim)):
                    if ti.static(self.cell_list.periodic[d]):
                        c[d] = (c[d] + self.cell_list.cells[d]) % self.cell_list.cells[d]
                    elif c[d] < 0 or c[d] >= self.cell_list.cells[d]:
                        valid = False
                if valid:
                    cell = self.cell_list.linear_index(c)
                    for j in range(self.cell_list.start[cell], self.cell_list.start[cell + 1]):
                        r_ij = self.cell_list.minimum_image(xi - position[j])
                        if r_ij.norm_sqr() < self.cell_list.support * self.cell_list.support:
                            if n < table.shape[1]:
                                table[i, n] = j
                            n += 1
            counts[i] = n

    def neighbour_table(self, particles, max_neighbours: int):
        """Explicit neighbour lists from a plain 3^d-cell scan, for verification.

        Returns (counts, table) with table[i, :counts[i]] the neighbours of i;
        raises if a particle has more than ``max_neighbours``.
        """
        table = np.full((self.cell_list.capacity, max_neighbours), -1, dtype=np.int32)
        counts = np.zeros(self.cell_list.capacity, dtype=np.int32)
        self._list(particles.position, table, counts)
        if counts.max() > max_neighbours:
            raise ValueError(f"a particle has {counts.max()} neighbours > max_neighbours={max_neighbours}")
        return counts, table
