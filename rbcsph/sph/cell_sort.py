"""The cell list's sort: particles binned into cells and put in cell order.

Two sorts give the same order (particles by cell, then by index within a cell): a
serial counting sort for the CPU, where a few threads gain nothing from a parallel one,
and a parallel counting sort for the other archs, where a serial loop would run on one
GPU thread (rbcsph.config.runtime.device_path). :class:`CellSort` is the base of
:class:`rbcsph.sph.cell_list.CellList`, whose fields it fills.
"""

import taichi as ti

#: Cells per block of the parallel sort's prefix sum.
SCAN_BLOCK = 256


class CellSort:
    """The sorts of :class:`rbcsph.sph.cell_list.CellList` (whose fields they use)."""

    @ti.kernel
    def _bin(self, position: ti.template()):
        self.bin_loops(position)

    @ti.func
    def bin_loops(self, position: ti.template()):
        """The serial counting sort (:attr:`order`, :attr:`start`) in Taichi scope."""
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.capacity):
            self.cell_of_particle[i] = self.linear_index(self.cell_coordinates(position[i]))
        ti.loop_config(serialize=self.serial_loops)
        for c in range(self.cell_count):
            self.fill[c] = 0
        # Serial counting sort: deterministic order inside each cell.
        ti.loop_config(serialize=True)
        for i in range(self.capacity):
            self.fill[self.cell_of_particle[i]] += 1
        ti.loop_config(serialize=True)
        for c in range(self.cell_count):
            if c == 0:
                self.start[0] = 0
            self.start[c + 1] = self.start[c] + self.fill[c]
            self.fill[c] = self.start[c]
        ti.loop_config(serialize=True)
        for i in range(self.capacity):
            c = self.cell_of_particle[i]
            self.order[self.fill[c]] = i
            self.fill[c] += 1

    # The parallel counting sort: cell counts by atomics, a two-level prefix sum (block
    # sums in parallel, the few block offsets serially), an atomic scatter, then each
    # cell's entries sorted by particle index: the serial sort's order exactly.
    @ti.kernel
    def _count(self, position: ti.template()):
        for i in range(self.capacity):
            self.cell_of_particle[i] = self.linear_index(self.cell_coordinates(position[i]))
        for c in range(self.cell_count):
            self.fill[c] = 0
        for i in range(self.capacity):
            ti.atomic_add(self.fill[self.cell_of_particle[i]], 1)
        for b in range(self.scan_blocks):
            total = 0
            for c in range(b * SCAN_BLOCK, ti.min((b + 1) * SCAN_BLOCK, self.cell_count)):
                total += self.fill[c]
            self.block_start[b + 1] = total

    @ti.kernel
    def _offsets(self):
        ti.loop_config(serialize=True)
        for b in range(self.scan_blocks):
            if b == 0:
                self.block_start[0] = 0
            self.block_start[b + 1] += self.block_start[b]

    @ti.kernel
    def _scatter(self):
        for b in range(self.scan_blocks):
            offset = self.block_start[b]
            for c in range(b * SCAN_BLOCK, ti.min((b + 1) * SCAN_BLOCK, self.cell_count)):
                self.start[c] = offset
                offset += self.fill[c]
                self.fill[c] = self.start[c]
        self.start[self.cell_count] = self.capacity
        for i in range(self.capacity):
            self.order[ti.atomic_add(self.fill[self.cell_of_particle[i]], 1)] = i
        for c in range(self.cell_count):  # insertion sort: a cell holds a few dozen particles
            for k in range(self.start[c] + 1, self.start[c + 1]):
                value, j = self.order[k], k - 1
                while j >= self.start[c] and self.order[j] > value:
                    self.order[j + 1] = self.order[j]
                    j -= 1
                self.order[j + 1] = value

    def _sort(self, position) -> None:
        if self.parallel_sort:
            self._count(position)
            self._offsets()
            self._scatter()
        else:
            self._bin(position)
