"""The issue's calibration step, in plain Taichi (not a test; not rbcsph's code).

Cell-list rebuild (counting sort, positions and velocities reordered into cell
order) + density summation + a simple pressure-force pass (p = c^2 (rho - rho0),
symmetric -m (p_a/rho_a^2 + p_b/rho_b^2) grad W), on a jittered hexagonal lattice
in a periodic 2-D box: the straightforward Taichi SPH step of SPH_Taichi-like
codes (cells one support wide, the 3 x-adjacent cells of each stencil row
as one index range, a support test per candidate).
Issue 7 quotes ~3.2 M particle-steps/s for it on one core here and asks the
full rbcsph step to cost at most 1.3 times as much. Measured in the same
process state as rbcsph's step, it tells how fast the machine is at the moment
(the shared vCPUs vary by 1.5x over an hour).

    python benchmarks/bare_step.py [--particles 80000] [--smoothing-ratio 1.5] [--threads 1]
"""

from __future__ import annotations

import argparse
import json
import math
import time


def run(particles: int, smoothing_ratio: float, threads: int, steps: int = 10, chunks: int = 5,
        precision: str = "f64") -> dict:  # fmt: skip
    import numpy as np
    import taichi as ti

    ti.init(arch=ti.cpu, default_fp=ti.f64 if precision == "f64" else ti.f32, cpu_max_num_threads=threads,
            offline_cache=True)  # fmt: skip
    rows = max(4, round(math.sqrt(particles / 2 / (2 * math.sqrt(3)))))
    columns = max(6, round(particles / 2 / rows))
    dx, dy = 1.0, math.sqrt(3.0)
    i, j = np.meshgrid(np.arange(columns), np.arange(rows), indexing="ij")
    base = np.stack([i.ravel() * dx, j.ravel() * dy], axis=1)
    lattice = np.concatenate([base, base + [0.5 * dx, 0.5 * dy]])
    length = np.array([columns * dx, rows * dy])
    rng = np.random.default_rng(1)
    lattice = (lattice + 0.2 * (rng.random(lattice.shape) - 0.5)) % length
    n = len(lattice)
    h = smoothing_ratio * 1.0
    support = 2.0 * h
    cells = tuple(int(v) for v in np.floor(length / support))
    cell_size = tuple(float(v) for v in length / np.array(cells))
    lx, ly = float(length[0]), float(length[1])
    mass = 1.0 * (lx * ly) / n
    alpha = 7.0 / (4.0 * math.pi * h * h)
    c2, rho0, dt = 1.0, 1.0, 0.02

    pos = ti.Vector.field(2, float, n)
    vel = ti.Vector.field(2, float, n)
    pos2 = ti.Vector.field(2, float, n)
    vel2 = ti.Vector.field(2, float, n)
    acc = ti.Vector.field(2, float, n)
    rho = ti.field(float, n)
    prs = ti.field(float, n)
    cell_of = ti.field(ti.i32, n)
    order = ti.field(ti.i32, n)
    count = ti.field(ti.i32, cells[0] * cells[1])
    start = ti.field(ti.i32, cells[0] * cells[1] + 1)
    pos.from_numpy(lattice)

    @ti.func
    def cell_index(x):
        cx = ti.min(ti.cast(x[0] / cell_size[0], ti.i32), cells[0] - 1)
        cy = ti.min(ti.cast(x[1] / cell_size[1], ti.i32), cells[1] - 1)
        return cy * cells[0] + cx, cx, cy

    @ti.func
    def row_ranges(cx, cy, oy):
        """The 3 x-adjacent cells of stencil row oy as (up to) two index ranges and
        the periodic shift of x_a for each: the x neighbours of a row are contiguous."""
        row = cy + oy
        shift_y = 0.0
        if row < 0:
            row += cells[1]
            shift_y = ly
        elif row >= cells[1]:
            row -= cells[1]
            shift_y = -ly
        first, last = cx - 1, cx + 1
        lo0, hi0 = ti.max(first, 0), ti.min(last, cells[0] - 1)
        ranges = ti.Vector([start[row * cells[0] + lo0], start[row * cells[0] + hi0 + 1], 0, 0])
        shift_x = 0.0
        if first < 0:
            ranges[2], ranges[3] = start[row * cells[0] + cells[0] - 1], start[row * cells[0] + cells[0]]
            shift_x = lx
        elif last >= cells[0]:
            ranges[2], ranges[3] = start[row * cells[0]], start[row * cells[0] + 1]
            shift_x = -lx
        return ranges, shift_x, shift_y

    @ti.kernel
    def rebuild():
        for a in range(n):
            x = pos[a] + dt * vel[a]
            x[0] -= lx * ti.floor(x[0] / lx)
            x[1] -= ly * ti.floor(x[1] / ly)
            pos[a] = x
            cell_of[a] = cell_index(x)[0]
        for c in count:
            count[c] = 0
        ti.loop_config(serialize=True)
        for a in range(n):
            count[cell_of[a]] += 1
        ti.loop_config(serialize=True)
        for c in range(cells[0] * cells[1]):
            if c == 0:
                start[0] = 0
            start[c + 1] = start[c] + count[c]
            count[c] = start[c]
        ti.loop_config(serialize=True)
        for a in range(n):
            c = cell_of[a]
            order[count[c]] = a
            count[c] += 1
        for k in range(n):
            pos2[k] = pos[order[k]]
            vel2[k] = vel[order[k]]
        for k in range(n):
            pos[k] = pos2[k]
            vel[k] = vel2[k]

    @ti.kernel
    def density():
        for a in range(n):
            _, cx, cy = cell_index(pos[a])
            total = 0.0
            for oy in range(-1, 2):
                ranges, shift_x, shift_y = row_ranges(cx, cy, oy)
                for part in ti.static(range(2)):
                    x_a = pos[a] + ti.Vector([shift_x if part == 1 else 0.0, shift_y])
                    for b in range(ranges[2 * part], ranges[2 * part + 1]):
                        r2 = (x_a - pos[b]).norm_sqr()
                        if r2 < support * support:
                            q = ti.sqrt(r2) / h
                            total += mass * alpha * (1 - 0.5 * q) ** 4 * (1 + 2 * q)
            rho[a] = total
            prs[a] = c2 * (total - rho0)

    @ti.kernel
    def force():
        for a in range(n):
            _, cx, cy = cell_index(pos[a])
            f = ti.Vector([0.0, 0.0])
            for oy in range(-1, 2):
                ranges, shift_x, shift_y = row_ranges(cx, cy, oy)
                for part in ti.static(range(2)):
                    x_a = pos[a] + ti.Vector([shift_x if part == 1 else 0.0, shift_y])
                    for b in range(ranges[2 * part], ranges[2 * part + 1]):
                        r_ab = x_a - pos[b]
                        r2 = r_ab.norm_sqr()
                        if 0 < r2 < support * support:
                            q = ti.sqrt(r2) / h
                            dw = -5 * alpha / (h * h) * (1 - 0.5 * q) ** 3  # W'/r
                            f -= mass * (prs[a] / rho[a] ** 2 + prs[b] / rho[b] ** 2) * dw * r_ab
            acc[a] = f
            vel[a] += dt * f

    def step():
        rebuild()
        density()
        force()

    step()
    ti.sync()
    timings, cpu = [], []
    for _ in range(chunks):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(steps):
            step()
        ti.sync()
        timings.append((time.perf_counter() - t0) / steps)
        cpu.append((time.process_time() - c0) / steps)
    best = min(timings)
    return {"particles": n, "smoothing_ratio": smoothing_ratio, "threads": threads, "precision": precision,
            "seconds_per_step": best, "particle_steps_per_second": n / best,
            "particle_steps_per_cpu_second": n / min(cpu), "cpu_over_wall_best_chunk": cpu[timings.index(best)] / best}  # fmt: skip


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--particles", type=int, default=80000)
    parser.add_argument("--smoothing-ratio", type=float, default=1.5)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--precision", default="f64", choices=["f64", "f32"])
    args = parser.parse_args(argv)
    result = run(args.particles, args.smoothing_ratio, args.threads, precision=args.precision)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
