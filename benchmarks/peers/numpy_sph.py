"""The baseline a user would write: weakly compressible SPH in NumPy + SciPy's cKDTree.

Same case and same pair terms as one rbcsph step (benchmarks/compare.py), written
the way a NumPy user would write them, without any compiled code of our own:

* neighbours: ``cKDTree(x, boxsize=L).query_pairs(2h, output_type="ndarray")``
  every step (periodic box), pair arrays i < j, minimum-image separations;
* density summation rho_a = m_a W(0) + sum_b m_b W_ab (Wendland C2, support 2h);
* linear (Boussinesq) EOS P = c^2 (rho - rho0 (1 - alpha (T - T0))) + p_bg;
* pressure force -m_b (P_a/rho_a^2 + P_b/rho_b^2) W'/r r_ab;
* central-force viscosity 2(d+2) mu V_a V_b (v_ab.r) r W'/r^3 (the rbcsph form;
  a Morris-type term costs the same pair arithmetic) and its heating;
* pairwise conduction 2 lambda_ab V_a V_b (T_a - T_b) W'/r, lambda_ab harmonic mean;
* kick-drift-kick with the rates at the predicted v*, T* (like rbcsph);
* scatter of pair terms with ``np.bincount`` (faster than ``np.add.at``).

Temperature is integrated directly (m c_v dT/dt = heat) instead of rbcsph's
Lagrangian entropy: the same pair work, a simpler EOS.

``self_test()`` checks the implementation; benchmarks/compare.py runs it before
timing. ``python benchmarks/peers/numpy_sph.py`` runs the checks and a short timing.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.spatial import cKDTree

NORMALISATION = {2: 7.0 / (4.0 * math.pi), 3: 21.0 / (16.0 * math.pi)}


def hexagonal_lattice(cells, spacing: float):
    """Hexagonal lattice of mean spacing ``spacing`` filling ``cells = (nx, ny)`` cells
    of two particles each (the layout of rbcsph.setup.lattice.periodic_lattice): (x, box)."""
    a = spacing * math.sqrt(2.0 / math.sqrt(3.0))
    edge = np.array([a, a * math.sqrt(3.0)])
    basis = np.array([[0.0, 0.0], [0.5 * a, 0.5 * edge[1]]])
    gx, gy = np.meshgrid(np.arange(cells[0]), np.arange(cells[1]), indexing="ij")
    corners = np.stack([gx.ravel(), gy.ravel()], axis=1) * edge
    x = (corners[:, None, :] + basis[None, :, :]).reshape(-1, 2) + 0.25 * spacing
    return x, np.asarray(cells) * edge


class Wendland:
    """Wendland C2 with support 2h: W and W'/r as vectorised NumPy functions."""

    def __init__(self, dim: int, h: float):
        self.dim, self.h, self.support = dim, float(h), 2.0 * h
        self.coefficient = NORMALISATION[dim] / h**dim

    def value(self, r):
        q = r / self.h
        t = np.maximum(1.0 - 0.5 * q, 0.0)
        return self.coefficient * t**4 * (1.0 + 2.0 * q)

    def derivative_over_r(self, r):
        t = np.maximum(1.0 - 0.5 * r / self.h, 0.0)
        return -5.0 * self.coefficient / (self.h * self.h) * t**3


class NumpySPH:
    """A periodic box of fluid, stepped with NumPy arrays.

    Parameters mirror the rbcsph benchmark: positions (N, d) in [0, box), masses,
    velocities, temperatures; rho0, alpha, T0 of the Boussinesq law; artificial
    sound speed c; background pressure p_bg; constant mu, lambda and c_v; fixed dt.
    """

    def __init__(self, position, box, h, mass, velocity, temperature, *, rho0=1.0, alpha=0.02, t0=1.0,
                 sound_speed=1.0, background_pressure=0.05, viscosity=0.01, conductivity=0.01,
                 heat_capacity=1.0, dt=0.05):  # fmt: skip
        self.x = np.array(position, dtype=np.float64)
        self.n, self.dim = self.x.shape
        self.box = np.asarray(box, dtype=np.float64)
        self.kernel = Wendland(self.dim, h)
        self.m = np.broadcast_to(np.asarray(mass, dtype=np.float64), (self.n,)).copy()
        self.v = np.broadcast_to(np.asarray(velocity, dtype=np.float64), (self.n, self.dim)).copy()
        self.T = np.broadcast_to(np.asarray(temperature, dtype=np.float64), (self.n,)).copy()
        self.rho0, self.alpha, self.t0 = rho0, alpha, t0
        self.c2, self.p_bg = sound_speed**2, background_pressure
        self.mu, self.lam, self.cv, self.dt = viscosity, conductivity, heat_capacity, dt
        self.wrap()
        self.v_pred, self.T_pred = self.v, self.T
        self.compute()

    # -- neighbours ---------------------------------------------------------------------------
    def wrap(self) -> None:
        self.x %= self.box
        self.x[self.x >= self.box] = 0.0  # x % L can round up to L for tiny negative x

    def pairs(self):
        """Pairs i < j within the support, minimum-image separations r_ij = x_i - x_j and r^2."""
        tree = cKDTree(self.x, boxsize=self.box)
        pairs = tree.query_pairs(self.kernel.support, output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
        r = self.x[i] - self.x[j]
        r -= self.box * np.round(r / self.box)
        r2 = np.einsum("ij,ij->i", r, r)
        return i, j, r, r2

    # -- the passes ---------------------------------------------------------------------------
    def density(self, i, j, r2):
        w = self.kernel.value(np.sqrt(r2))
        rho = self.m * self.kernel.value(0.0)
        rho += np.bincount(i, self.m[j] * w, self.n) + np.bincount(j, self.m[i] * w, self.n)
        return rho

    def compute(self) -> None:
        """Density, EOS and rates (acceleration, dT/dt) at the predicted state."""
        i, j, r, r2 = self.pairs()
        self.pair_count = len(i)
        rho = self.rho = self.density(i, j, r2)
        T = self.T_pred
        P = self.c2 * (rho - self.rho0 * (1.0 - self.alpha * (T - self.t0))) + self.p_bg
        pt = P / rho**2
        V = self.m / rho
        dw = self.kernel.derivative_over_r(np.sqrt(r2))  # W'/r <= 0
        # Pressure: per unit mass, F_ij = -(pt_i + pt_j) W'/r r_ij; a_i = m_j F_ij, a_j = -m_i F_ij.
        f_p = -(pt[i] + pt[j]) * dw
        # Viscosity (central force): common = (d+2) mu V_i V_j (v_ij.r) W'/r / r^2.
        vr = np.einsum("ij,ij->i", self.v_pred[i] - self.v_pred[j], r)
        common = (self.dim + 2) * self.mu * V[i] * V[j] * vr * dw / r2
        heat_visc = -common * vr  # each particle of the pair gets this (>= 0)
        # Conduction (pairwise, harmonic mean of equal lambdas = lambda).
        heat_cond = 2.0 * self.lam * V[i] * V[j] * (T[i] - T[j]) * dw
        # Force on i (a vector along r): m_i a_i = m_i m_j f_p r + 2 common r; on j the opposite.
        scalar = self.m[i] * self.m[j] * f_p + 2.0 * common
        force = np.empty((self.n, self.dim))
        for d in range(self.dim):
            fr = scalar * r[:, d]
            force[:, d] = np.bincount(i, fr, self.n) - np.bincount(j, fr, self.n)
        self.a = force / self.m[:, None]
        heat = np.bincount(i, heat_visc + heat_cond, self.n) + np.bincount(j, heat_visc - heat_cond, self.n)
        self.heat = heat
        self.T_rate = heat / (self.m * self.cv)
        self._last = {"i": i, "j": j, "r": r, "common": common, "heat_visc": heat_visc, "heat_cond": heat_cond}

    def step(self) -> None:
        """Kick-drift, neighbours + density + EOS + rates at v*, T*, kick."""
        dt = self.dt
        self.v = self.v + 0.5 * dt * self.a
        self.T = self.T + 0.5 * dt * self.T_rate
        self.x += dt * self.v
        self.wrap()
        self.v_pred = self.v + 0.5 * dt * self.a
        self.T_pred = self.T + 0.5 * dt * self.T_rate
        self.compute()
        self.v = self.v + 0.5 * dt * self.a
        self.T = self.T + 0.5 * dt * self.T_rate

    def run(self, steps: int) -> None:
        for _ in range(steps):
            self.step()

    def neighbours_per_particle(self) -> float:
        return 2.0 * self.pair_count / self.n


def periodic_box(cells, spacing=1.0, smoothing_ratio=1.5, jitter_fraction=0.2, seed=1, **options) -> NumpySPH:
    """The benchmark case of benchmarks/throughput.py: jittered hexagonal lattice, T = 1 + 0.05 sin(2 pi x/Lx),
    velocities 0.01 N(0, 1), masses rho0 dr^2 scaled so that the mean summed density is rho0."""
    x, box = hexagonal_lattice(cells, spacing)
    if jitter_fraction > 0:
        x = x + np.random.default_rng(seed).uniform(-jitter_fraction * spacing, jitter_fraction * spacing, x.shape)
    x %= box
    temperature = 1.0 + 0.05 * np.sin(2 * np.pi * x[:, 0] / x[:, 0].max())
    velocity = 0.01 * np.random.default_rng(1).standard_normal(x.shape)
    sph = NumpySPH(x, box, smoothing_ratio * spacing, spacing**2, velocity, temperature, **options)
    sph.m *= 1.0 / sph.rho.mean()  # mean density 1 (rbcsph matches it per particle)
    sph.compute()
    return sph


# -- correctness checks -------------------------------------------------------------------------
def _brute_force_pairs(x, box, support):
    d = x[:, None, :] - x[None, :, :]
    d -= box * np.round(d / box)
    r2 = np.einsum("ijk,ijk->ij", d, d)
    i, j = np.nonzero(np.triu(r2 < support * support, k=1))
    return set(zip(i.tolist(), j.tolist()))


def self_test(verbose: bool = False) -> dict:
    """Checks run before timing; raises AssertionError on failure. Returns the measured values."""
    results = {}
    # 1. Neighbour pairs equal brute force (periodic, random points, several cells per side).
    rng = np.random.default_rng(3)
    box = np.array([9.0, 7.5])
    x = rng.uniform(0, 1, (400, 2)) * box
    sph = NumpySPH(x, box, 1.2, 1.0, 0.0, 1.0)
    i, j, _, _ = sph.pairs()
    mine = set(zip(np.minimum(i, j).tolist(), np.maximum(i, j).tolist()))
    reference = _brute_force_pairs(sph.x, box, 2.4)
    assert mine == reference, f"pair sets differ: {len(mine)} vs {len(reference)}"
    results["pairs_equal_brute_force"] = len(mine)
    # 2. Density of a perfect hexagonal lattice: uniform, and equal to the direct lattice sum
    #    (an image sum without the tree) to 1e-12; its ratio to the lattice density m/dr^2 is
    #    the kernel's discretisation error at h/dr = 1.5 (reported, checked to 1e-2).
    x, box = hexagonal_lattice((12, 7), 1.0)
    sph = NumpySPH(x, box, 1.5, 1.0, 0.0, 1.0)
    kernel = sph.kernel
    shifts = np.array([[a, b] for a in (-1, 0, 1) for b in (-1, 0, 1)]) * box
    r = np.linalg.norm((x[None, :, :] + shifts[:, None, :]) - x[0], axis=-1).ravel()
    direct = float(np.sum(kernel.value(r[r < kernel.support])))
    spread = float(np.ptp(sph.rho) / sph.rho.mean())
    assert spread < 1e-12, f"lattice density not uniform: {spread}"
    assert abs(sph.rho[0] / direct - 1) < 1e-12, (sph.rho[0], direct)
    lattice_error = float(sph.rho.mean() - 1.0)
    assert abs(lattice_error) < 1e-2, lattice_error
    results["lattice_density_over_nominal_minus_1"] = lattice_error
    results["lattice_density_spread"] = spread
    # 3. Momentum conserved to round-off over 20 steps of the jittered, moving box; the
    #    dissipative pair terms conserve energy pair by pair (viscous power = heating,
    #    conduction sums to zero).
    sph = periodic_box((10, 6), smoothing_ratio=1.5)
    p0 = (sph.m[:, None] * sph.v).sum(axis=0)
    scale = float(np.sum(sph.m[:, None] * np.abs(sph.v)))
    sph.run(20)
    drift = float(np.max(np.abs((sph.m[:, None] * sph.v).sum(axis=0) - p0)) / scale)
    assert drift < 1e-13, f"momentum drift {drift}"
    results["momentum_drift_relative"] = drift
    last = sph._last
    ii, jj, rr, common = last["i"], last["j"], last["r"], last["common"]
    # Viscous forces scattered onto the particles, their power at v*, and the scattered heating.
    viscous_force = np.stack([np.bincount(ii, 2.0 * common * rr[:, d], sph.n)
                              - np.bincount(jj, 2.0 * common * rr[:, d], sph.n) for d in range(sph.dim)], axis=1)
    viscous_power = float(np.sum(viscous_force * sph.v_pred))
    heating = float(np.sum(np.bincount(ii, last["heat_visc"], sph.n) + np.bincount(jj, last["heat_visc"], sph.n)))
    balance = abs(viscous_power + heating) / max(abs(heating), 1e-300)
    assert heating > 0 and balance < 1e-10, f"viscous power {viscous_power} vs heating {heating}"
    conduction = float(np.sum(np.bincount(ii, last["heat_cond"], sph.n) - np.bincount(jj, last["heat_cond"], sph.n)))
    assert abs(conduction) < 1e-12 * max(float(np.sum(np.abs(last["heat_cond"]))), 1e-300) + 1e-300
    results["viscous_energy_balance_relative"] = balance
    results["conduction_heat_sum"] = conduction
    if verbose:
        for key, value in results.items():
            print(f"  {key}: {value}")
    return results


def measure(cells, smoothing_ratio: float, steps: int, chunks: int) -> dict:
    """Best-of-chunks timing of the full NumPy step on the benchmark box."""
    start = time.perf_counter()
    sph = periodic_box(cells, smoothing_ratio=smoothing_ratio)
    sph.step()
    setup = time.perf_counter() - start
    timings, cpu = [], []
    for _ in range(chunks):
        t0, c0 = time.perf_counter(), time.process_time()
        sph.run(steps)
        timings.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    best = min(timings)
    return {
        "particles": sph.n,
        "dim": sph.dim,
        "smoothing_ratio": smoothing_ratio,
        "neighbours_per_particle": sph.neighbours_per_particle(),
        "steps_per_chunk": steps,
        "chunks": chunks,
        "chunk_seconds": timings,
        "chunk_cpu_seconds": cpu,
        "cpu_seconds_per_step": min(cpu) / steps,
        "particle_steps_per_cpu_second": sph.n * steps / min(cpu),
        "cpu_over_wall_best_chunk": cpu[timings.index(best)] / best,
        "seconds_per_step": best / steps,
        "particle_steps_per_second": sph.n * steps / best,
        "setup_and_first_step_seconds": setup,
    }


if __name__ == "__main__":
    print("self test:")
    self_test(verbose=True)
    print(measure((38, 66), 1.5, 3, 2))
