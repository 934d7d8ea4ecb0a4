"""Onset of convection: linear modes about conduction (theta = 1 - z, psi = 0).

Non-dimensional units as in steady.py. Linearised, the equations of steady.py are

    -(1/Pr) d/dt lap psi = -lap^2 psi + Ra dT/dx,      d/dt T = -d psi/dx + lap T.

Rigid walls with isothermal plates and adiabatic side walls make this problem
self-adjoint, so the growth rates are real (exchange of stabilities) and onset is
where J(Ra) is singular: with T = lap_T^-1 d psi/dx,

    lap^2 psi = Ra M psi,   M = d/dx lap_T^-1 d/dx   (symmetric-definite pencil).

Its eigenvalues Ra_1 < Ra_2 < ... are the onset Rayleigh numbers of the box's
modes, the k-roll modes among them; the eigenvectors seed the steady branches.
growth_rate checks the crossing directly: sigma(Ra) from J v = sigma B v.

A periodic cell separates into Fourier modes exp(i k x); for one k the same
pencil is 1-D in z (d/dx -> i k): (D^4 - 2 k^2 D^2 + k^4) f = Ra k^2 (k^2 - D^2)^-1 f,
which gives Chandrasekhar's 1707.76 at k = 3.117.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg
import scipy.optimize

from . import chebyshev as cheb
from . import steady
from .grid import Layout


@dataclasses.dataclass
class Mode:
    """A neutral mode: onset Rayleigh number, roll count, psi and T on the grid."""

    ra: float
    rolls: int
    psi: np.ndarray
    t: np.ndarray


def onset_modes(g: Layout, count: int = 12) -> list[Mode]:
    """The count lowest neutral modes of the grid's geometry (box or periodic)."""
    k = steady.kron_ops(g)
    m = k["tdx"] @ np.linalg.solve(k["tlap"], k["dx"])
    mu, vec = scipy.linalg.eig(m, k["bih"])  # mu = 1 / Ra
    keep = np.isfinite(mu) & (mu.real > 1e-12) & (np.abs(mu.imag) < 1e-8 * np.abs(mu.real))
    mu, vec = mu.real[keep], vec[:, keep].real
    order = np.argsort(-mu)[: 2 * count]  # periodic pairs count once
    modes = []
    for i in order:
        if any(abs(1.0 / mu[i] - m.ra) < 1e-6 * m.ra for m in modes):  # a periodic pair's second member
            continue
        if g.kind == "periodic":
            # Each periodic mode is a degenerate (cos, sin) pair, returned in an arbitrary basis of
            # its plane; the Newton solver needs the mirror-symmetric member. The projections of the
            # plane's vectors all lie along it: their leading singular vector is that member.
            pair = np.flatnonzero(np.abs(mu - mu[i]) < 1e-6 * mu[i])
            projected = [steady.mirror(g, *_fields(g, k, vec[:, j])) for j in pair]
            weights = np.linalg.svd(np.stack([ps.ravel() for ps, _ in projected], axis=1), full_matrices=False)[2][0]
            psi = sum(w * ps for w, (ps, _) in zip(weights, projected))
            t = sum(w * ts for w, (_, ts) in zip(weights, projected))
        else:
            psi, t = _fields(g, k, vec[:, i])
        scale = np.abs(psi).max()
        state = steady.State(g, 1.0 / mu[i], 1.0, psi / scale, t / scale)
        modes.append(Mode(state.ra, steady.rolls(state), state.psi, state.t))
    return modes[:count]


def _fields(g: Layout, k: dict, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """psi and its temperature T = lap_T^-1 d psi/dx on the grid."""
    t = np.linalg.solve(k["tlap"], k["dx"] @ psi)
    return psi.reshape(g.shape), t.reshape(g.shape)


def critical_rayleigh(g: Layout) -> float:
    """Lowest onset Rayleigh number of the grid's geometry."""
    return onset_modes(g, 1)[0].ra


def growth_rate(g: Layout, ra: float, pr: float = 0.71) -> float:
    """Largest real part of sigma in J v = sigma B v about conduction [kappa / L^2]."""
    zero = np.zeros(g.shape)
    s = steady.stability(steady.State(g, ra, pr, zero, zero), count=1)
    return s["leading"][0][0]


def periodic_critical(wavenumber: float = 3.117, nz: int = 32) -> float:
    """Ra_c of one Fourier mode between rigid isothermal plates (1-D pencil in z)."""
    d = cheb.clamped_ops(nz, 0.0, 1.0)
    dt = cheb.dirichlet_ops(nz, 0.0, 1.0)
    eye = np.eye(nz - 1)
    k2 = wavenumber**2
    bih = d[3] - 2 * k2 * d[1] + k2**2 * eye
    m = k2 * np.linalg.inv(k2 * eye - dt[1])
    mu = scipy.linalg.eigvals(m, bih)
    mu = mu[np.isfinite(mu)].real
    return float(1.0 / mu.max())


def periodic_minimum(nz: int = 32) -> tuple[float, float]:
    """(k_c, Ra_c): the minimum of the neutral curve Ra(k)."""
    res = scipy.optimize.minimize_scalar(lambda k: periodic_critical(k, nz), bracket=(2.8, 3.1, 3.4), tol=1e-10)
    return float(res.x), float(res.fun)
