"""Boussinesq convection in a closed unit box (2-D or 3-D, one code) on a staggered grid.

Non-dimensional free-fall units: lengths in L, velocities in U = sqrt(g alpha dT L),
times in L / U, temperature T in dT with T = 1 on the bottom plate and T = 0 on the top;
nu = sqrt(Pr / Ra), kappa = 1 / sqrt(Ra Pr). With theta = T - (1 - z),

    du/dt + div(u u) = -grad p + nu lap u + theta e_z,     div u = 0,
    dtheta/dt + div(u T) = kappa lap theta,

no slip on every wall, theta = 0 on the plates and d theta / dn = 0 on the side
walls. The last array axis is vertical.

Discretisation: marker-and-cell grid, n_a cells along axis a (h_a = 1 / n_a), theta
and p at cell centres, u_a on the interior a-faces; second-order central differences,
advection in conservative (energy-conserving) form, the 2d+1-point Laplacian with
ghost values for the wall conditions: spatial error O(h^2). Time stepping: backward
Euler for diffusion, forward Euler for advection and buoyancy, incremental pressure
correction in rotational form. Each 1-D operator is diagonalised by a fast sine or
cosine transform (DST-I on faces between walls, DST-II / DCT-II for a Dirichlet /
Neumann condition at cell centres), so the implicit solves and the pressure Poisson
equation are direct. The pressure increment vanishes at a fixed point of the step,
so a steady state of the step solves the spatial scheme whatever dt (dt sets only
how fast, and whether, time stepping gets there); likewise a neutral mode of the
linearised scheme is a fixed point of the linear step, so growth rates measured
with any dt change sign at the spatial scheme's own onset.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.fft as sfft
import scipy.optimize
import scipy.sparse.linalg as sla

# per-axis kinds: 'n' a-faces between walls (value 0 on the walls), 'd' Dirichlet
# at cell centres (ghost = -value), 'c' Neumann at cell centres (ghost = value)


@dataclasses.dataclass(frozen=True)
class Box:
    """A closed unit box of n[a] cells along axis a (the last axis vertical)."""

    n: tuple[int, ...]
    ra: float
    pr: float

    dim = property(lambda self: len(self.n))
    h = property(lambda self: 1.0 / np.asarray(self.n, float))
    nu = property(lambda self: float(np.sqrt(self.pr / self.ra)))
    kappa = property(lambda self: float(1.0 / np.sqrt(self.ra * self.pr)))

    def u_kinds(self, a: int) -> str:
        return "".join("n" if b == a else "d" for b in range(self.dim))

    @property
    def t_kinds(self) -> str:
        return "c" * (self.dim - 1) + "d"

    def shape(self, kinds: str) -> tuple[int, ...]:
        return tuple(m - 1 if k == "n" else m for m, k in zip(self.n, kinds))

    def shapes(self) -> list:
        """Array shapes of u[0], ..., u[dim - 1], theta, p."""
        return [self.shape(self.u_kinds(a)) for a in range(self.dim)] + [tuple(self.n)] * 2

    def z(self) -> np.ndarray:
        """Cell-centre heights, shaped to broadcast against a centred field."""
        m = self.n[-1]
        return ((np.arange(m) + 0.5) / m).reshape((1,) * (self.dim - 1) + (m,))


@dataclasses.dataclass
class State:
    """Velocity components u[a] (interior a-faces), theta and p (cell centres)."""

    u: list
    theta: np.ndarray
    p: np.ndarray

    def vector(self) -> np.ndarray:
        return np.concatenate([f.ravel() for f in (*self.u, self.theta, self.p)])


def zero_state(box: Box) -> State:
    """The conduction state."""
    return from_vector(box, np.zeros(sum(int(np.prod(s)) for s in box.shapes())))


def from_vector(box: Box, q: np.ndarray) -> State:
    """The state whose vector() is q (views into q)."""
    ends = np.cumsum([int(np.prod(s)) for s in box.shapes()])
    parts = [c.reshape(s) for c, s in zip(np.split(q, ends[:-1]), box.shapes())]
    return State(parts[:-2], parts[-2], parts[-1])


def _inner(x: np.ndarray, axes) -> np.ndarray:
    """x without its first and last entries along each of axes (ghosts dropped)."""
    for c in axes:
        x = _sl(x, c, slice(1, -1))
    return x


def _sl(x: np.ndarray, axis: int, sl: slice) -> np.ndarray:
    idx = [slice(None)] * x.ndim
    idx[axis] = sl
    return x[tuple(idx)]


def _avg(x: np.ndarray, axis: int) -> np.ndarray:
    return 0.5 * (_sl(x, axis, slice(1, None)) + _sl(x, axis, slice(None, -1)))


def _pad(f: np.ndarray, kinds: str, only=None) -> np.ndarray:
    """f with its wall values ('n') or ghost cells ('d', 'c') added along each axis."""
    for a, k in enumerate(kinds):
        if only is not None and a not in only:
            continue
        lo, hi = _sl(f, a, slice(0, 1)), _sl(f, a, slice(-1, None))
        if k == "n":
            lo, hi = np.zeros_like(lo), np.zeros_like(hi)
        elif k == "d":
            lo, hi = -lo, -hi
        f = np.concatenate([lo, f, hi], axis=a)
    return f


def laplacian(f: np.ndarray, kinds: str, h) -> np.ndarray:
    """The discrete Laplacian with the wall conditions of kinds (the implicit solves invert it)."""
    g = _pad(f, kinds)
    return sum(_inner(np.diff(g, 2, axis=a), [b for b in range(f.ndim) if b != a]) / h[a] ** 2
               for a in range(f.ndim))


def _eigenvalues(box: Box, kinds: str) -> np.ndarray:
    """Eigenvalues of the discrete Laplacian in the transform basis of kinds."""
    lam = 0.0
    for a, (m, k) in enumerate(zip(box.n, kinds)):
        wave = {"n": np.arange(1, m), "d": np.arange(1, m + 1), "c": np.arange(m)}[k]
        shape = [1] * box.dim
        shape[a] = wave.size
        lam = lam - ((2.0 - 2.0 * np.cos(np.pi * wave / m)) / box.h[a] ** 2).reshape(shape)
    return lam


def _transform(f: np.ndarray, kinds: str, inverse: bool = False) -> np.ndarray:
    """Orthonormal DST-I ('n'), DST-II ('d'), DCT-II ('c') along each axis, or the inverses."""
    for a, k in enumerate(kinds):
        fn = (sfft.idct if inverse else sfft.dct) if k == "c" else (sfft.idst if inverse else sfft.dst)
        f = fn(f, type=1 if k == "n" else 2, axis=a, norm="ortho")
    return f


def solve(r: np.ndarray, box: Box, kinds: str, a: float | None) -> np.ndarray:
    """(1 - a lap) f = r; a = None solves lap f = r (Neumann: zero mean, mode 0 dropped)."""
    lam = _eigenvalues(box, kinds)
    c = _transform(r, kinds)
    if a is None:
        c = np.where(lam == 0.0, 0.0, c / np.where(lam == 0.0, 1.0, lam))
    else:
        c = c / (1.0 - a * lam)
    return _transform(c, kinds, inverse=True)


def divergence(box: Box, u: list) -> np.ndarray:
    return sum(np.diff(_pad(u[a], box.u_kinds(a), only=(a,)), axis=a) / box.h[a] for a in range(box.dim))


def gradient(box: Box, p: np.ndarray, a: int) -> np.ndarray:
    return np.diff(p, axis=a) / box.h[a]


def advection(box: Box, u: list) -> list:
    """div(u u_a) at the u_a points, conservative central form (energy conserving)."""
    full = [_pad(u[a], box.u_kinds(a)) for a in range(box.dim)]  # walls and ghosts on every axis
    out = []
    for a in range(box.dim):
        acc = 0.0
        for b in range(box.dim):
            if b == a:  # flux u_a^2 at the cell centres
                f = np.diff(_avg(full[a], a) ** 2, axis=a)
            else:  # flux u_a u_b at the (a, b) edges, walls included
                f = _sl(np.diff(_avg(full[a], b) * _avg(full[b], a), axis=b), a, slice(1, -1))
            acc = acc + _inner(f, [c for c in range(box.dim) if c not in (a, b)]) / box.h[b]
        out.append(acc)
    return out


def heat_flux_divergence(box: Box, u: list, temp: np.ndarray) -> np.ndarray:
    """div(u T) at the cell centres; T averaged to the interior faces (u = 0 on walls)."""
    out = 0.0
    for b in range(box.dim):
        flux = _pad(u[b] * _avg(temp, b), box.u_kinds(b), only=(b,))
        out = out + np.diff(flux, axis=b) / box.h[b]
    return out


def step(box: Box, s: State, dt: float, linear: bool = False) -> State:
    """One step: u* = u + dt (-N - grad p + theta e_z + nu lap u*); project; theta likewise.

    linear=True linearises about conduction: no momentum advection, and T in the heat
    flux is the conduction profile 1 - z only (its divergence gives -w).
    """
    adv = [0.0] * box.dim if linear else advection(box, s.u)
    ustar = []
    for a in range(box.dim):
        r = s.u[a] + dt * (-adv[a] - gradient(box, s.p, a))
        if a == box.dim - 1:
            r = r + dt * _avg(s.theta, a)
        ustar.append(solve(r, box, box.u_kinds(a), dt * box.nu))
    div = divergence(box, ustar)
    phi = solve(div / dt, box, "c" * box.dim, None)
    u = [ustar[a] - dt * gradient(box, phi, a) for a in range(box.dim)]
    # rotational form: the pressure carries no memory of its increments (no slowly
    # decaying pressure modes at large nu dt / h^2); mean p fixed at 0 (p + c is neutral)
    p = s.p + phi - box.nu * div
    temp = (1.0 - box.z()) * np.ones(box.n) + (0.0 if linear else s.theta)
    r = s.theta - dt * heat_flux_divergence(box, s.u, temp)
    return State(u, solve(r, box, box.t_kinds, dt * box.kappa), p - p.mean())


def nusselt(box: Box, s: State) -> dict:
    """Nu at both plates (one-sided wall gradient) and 1 + <w T> / kappa.

    The volume mean is the trapezoid rule over the horizontal face planes (w = 0 on
    the plates); with the conservative heat flux the three agree exactly for a
    steady state, so their spread measures unsteadiness, not resolution.
    """
    hz = box.h[-1]
    lead = tuple(range(box.dim - 1))
    bottom = 1.0 - 2.0 * np.mean(_sl(s.theta, -1, slice(0, 1))) / hz
    top = 1.0 + 2.0 * np.mean(_sl(s.theta, -1, slice(-1, None))) / hz
    temp = s.theta + (1.0 - box.z())
    wt = np.mean(s.u[-1] * _avg(temp, box.dim - 1), axis=lead)
    return {"bottom": float(bottom), "top": float(top), "volume": float(1.0 + hz * np.sum(wt) / box.kappa)}


def cfl_dt(box: Box, s: State, courant: float = 0.35, dt_max: float = 0.1) -> float:
    """Step limited by the advective Courant number and by forward Euler's u^2 dt < 2 nu."""
    umax = max(max(float(np.abs(v).max()) for v in s.u), 1e-12)
    return float(min(dt_max, courant * box.h.min() / umax, 0.5 * box.nu / umax**2))


def integrate(box: Box, s: State, t_end: float, tol: float = 1e-9, dt_max: float = 0.1) -> tuple[State, dict]:
    """Step to t_end or until max |d(u, theta)/dt| < tol; records (t, Nu_bottom, max|w|) per time unit."""
    t, history, rate, next_out = 0.0, [], np.inf, 0.0
    while t < t_end and rate > tol:
        dt = cfl_dt(box, s, dt_max=dt_max)
        new = step(box, s, dt)
        rate = max(float(np.abs(new.theta - s.theta).max()),
                   *(float(np.abs(x - y).max()) for x, y in zip(new.u, s.u))) / dt
        s, t = new, t + dt
        if not np.isfinite(rate):
            raise FloatingPointError(f"time stepping blew up at t = {t:.3f} on {box.n}")
        if t >= next_out:
            history.append([t, nusselt(box, s)["bottom"], float(np.abs(s.u[-1]).max())])
            next_out += 1.0
    return s, {"time": t, "rate": rate, "history": history}


def newton(box: Box, s: State, dt: float = 0.5, tol: float = 1e-9, max_iter: int = 40) -> tuple[State, dict]:
    """Steady state by Newton-Krylov on (step(q) - q) / dt (Stokes-preconditioned).

    Converges to steady states whether stable or not; dt only preconditions (the
    implicit diffusion inverts the stiff part). residual: max |step(q) - q| / dt.
    """
    def f(q):
        return (step(box, from_vector(box, q), dt).vector() - q) / dt

    try:
        q, done = scipy.optimize.newton_krylov(f, s.vector(), f_tol=tol, maxiter=max_iter, method="lgmres",
                                               inner_maxiter=60), True
    except scipy.optimize.NoConvergence as err:  # reported, not hidden
        q, done = err.args[0], False
    return from_vector(box, q), {"residual": float(np.abs(f(q)).max()), "converged": done}


def leading_growth(box: Box, s: State | None = None, dt: float = 0.5, steps: int = 4, k: int = 4,
                   seed: int = 0) -> np.ndarray:
    """Leading growth rates (1 / time unit) of perturbations: Arnoldi on the step map.

    About conduction (s None) the linear step is used; about a steady state s, the
    map's Jacobian by forward differences (dt should then keep forward-Euler advection
    stable, see cfl_dt). sigma = ln|mu| / (steps dt), mu the eigenvalues of `steps`
    steps; sorted, largest first.
    """
    def run(x, linear):
        for _ in range(steps):
            x = step(box, x, dt, linear=linear)
        return x.vector()

    if s is None:
        def apply(v):
            return run(from_vector(box, v.copy()), True)
    else:
        q0, base = s.vector(), run(s, False)

        def apply(v):
            eps = 1e-6 * max(1.0, np.abs(q0).max()) / max(np.linalg.norm(v), 1e-300)
            return (run(from_vector(box, q0 + eps * v), False) - base) / eps
    size = sum(int(np.prod(sh)) for sh in box.shapes())
    op = sla.LinearOperator((size, size), matvec=apply, dtype=float)
    v0 = np.random.default_rng(seed).normal(size=size)
    mu = sla.eigs(op, k=k, which="LM", v0=v0, ncv=max(2 * k + 1, 20), tol=1e-9, return_eigenvectors=False)
    return np.sort(np.log(np.abs(mu)) / (steps * dt))[::-1]


def resample(box: Box, s: State, fine: Box) -> State:
    """Spectral (sine / cosine series) interpolation of s onto the grid of fine."""
    def one(f, kinds):
        c = _transform(f, kinds)
        out = np.zeros(fine.shape(kinds))
        out[tuple(slice(0, m) for m in c.shape)] = c
        return _transform(out, kinds, inverse=True) * np.sqrt(np.prod(np.divide(fine.n, box.n)))

    u = [one(s.u[a], box.u_kinds(a)) for a in range(box.dim)]
    return State(u, one(s.theta, box.t_kinds), one(s.p, "c" * box.dim))
