"""Interpolation on tables: NumPy set-up helpers and a Taichi cubic Hermite table.

Used by :class:`rbcsph.fluids.eos.TableLaw` (docs/physics.md §4.3, the isobar rho_th(s), T_th(s),
h_th(s)) and by :class:`rbcsph.fluids.transport.TabulatedTransport`.

The NumPy helpers run once at set-up: 4-point (local cubic) Lagrange resampling, a
4th-order derivative on a uniform grid and a 4th-order cumulative integral, so that
resampling an isobar onto a uniform grid keeps the O(dx^4) accuracy of the Hermite
table. :class:`HermiteTable` is what kernels read: values and slopes on a uniform grid,
O(1) cell lookup, clamped to the table ends, with the derivatives and the integral of
the *same* piecewise cubic (so d/dx of ``integral`` is ``value`` exactly).
"""

import numpy as np
import taichi as ti

from rbcsph.fluids.eos.base import float_dtype


def _stencil_start(x_nodes: np.ndarray, x_eval: np.ndarray) -> np.ndarray:
    """First index of the 4-node stencil around each point (centred on its cell)."""
    cell = np.clip(np.searchsorted(x_nodes, x_eval, side="right") - 1, 0, len(x_nodes) - 2)
    return np.clip(cell - 1, 0, len(x_nodes) - 4)


def local_cubic(x_nodes, y_nodes, x_eval, derivative: bool = False) -> np.ndarray:
    """Piecewise cubic Lagrange interpolation through the 4 nodes around each point.

    Error O(dx^4) for the value, O(dx^3) for the derivative, on non-uniform nodes.

    Parameters
    ----------
    x_nodes : (n,) strictly increasing array, n >= 4.
    y_nodes : (n,) array.
    x_eval : array of points (extrapolates with the end stencils).
    derivative : bool
        Return the derivative of the local cubic instead of its value.
    """
    x_nodes = np.asarray(x_nodes, dtype=np.float64)
    y_nodes = np.asarray(y_nodes, dtype=np.float64)
    x_eval = np.asarray(x_eval, dtype=np.float64)
    if len(x_nodes) < 4:
        raise ValueError(f"local cubic interpolation needs >= 4 nodes, got {len(x_nodes)}")
    start = _stencil_start(x_nodes, x_eval)
    xs = np.stack([x_nodes[start + k] for k in range(4)])  # (4, m)
    ys = np.stack([y_nodes[start + k] for k in range(4)])
    result = np.zeros_like(x_eval)
    for a in range(4):
        others = [b for b in range(4) if b != a]
        denominator = np.prod([xs[a] - xs[b] for b in others], axis=0)
        if derivative:
            numerator = sum(
                np.prod([x_eval - xs[b] for b in others if b != c], axis=0) for c in others
            )
        else:
            numerator = np.prod([x_eval - xs[b] for b in others], axis=0)
        result += ys[a] * numerator / denominator
    return result


def hermite(x_nodes, y_nodes, slopes, x_eval) -> np.ndarray:
    """Piecewise cubic Hermite through (x_nodes, y_nodes) with the given slopes.

    Error O(dx^4) with a constant 1/384 (local cubics: about 1/40) when the slopes
    are exact, e.g. dT/ds = T/c_p on an isobar.
    """
    x_nodes = np.asarray(x_nodes, dtype=np.float64)
    x_eval = np.asarray(x_eval, dtype=np.float64)
    j = np.clip(np.searchsorted(x_nodes, x_eval, side="right") - 1, 0, len(x_nodes) - 2)
    width = x_nodes[j + 1] - x_nodes[j]
    t = (x_eval - x_nodes[j]) / width
    y, m = np.asarray(y_nodes, dtype=np.float64), np.asarray(slopes, dtype=np.float64)
    return ((2 * t**3 - 3 * t**2 + 1) * y[j] + (t**3 - 2 * t**2 + t) * width * m[j]
            + (-2 * t**3 + 3 * t**2) * y[j + 1] + (t**3 - t**2) * width * m[j + 1])


def cumulative_integral(x_nodes, integrand) -> np.ndarray:
    """Integral of node data from x_nodes[0] to each node, 4th order on non-uniform nodes.

    Each cell integrates the local cubic of :func:`local_cubic` exactly with 2-point
    Gauss-Legendre quadrature (exact for cubics). Used for s = int c_p d(ln T).
    """
    x_nodes = np.asarray(x_nodes, dtype=np.float64)
    width = np.diff(x_nodes)
    middle = 0.5 * (x_nodes[:-1] + x_nodes[1:])
    offset = width / (2.0 * np.sqrt(3.0))
    cell = 0.5 * width * (
        local_cubic(x_nodes, integrand, middle - offset)
        + local_cubic(x_nodes, integrand, middle + offset)
    )
    return np.concatenate([[0.0], np.cumsum(cell)])


def uniform_derivative(y, dx: float) -> np.ndarray:
    """4th-order finite-difference derivative of samples on a uniform grid (n >= 5)."""
    y = np.asarray(y, dtype=np.float64)
    if len(y) < 5:
        raise ValueError(f"uniform_derivative needs >= 5 samples, got {len(y)}")
    d = np.empty_like(y)
    d[2:-2] = (y[:-4] - 8.0 * y[1:-3] + 8.0 * y[3:-1] - y[4:]) / 12.0
    # one-sided 5-point formulas at the two nodes next to each end
    d[0] = (-25.0 * y[0] + 48.0 * y[1] - 36.0 * y[2] + 16.0 * y[3] - 3.0 * y[4]) / 12.0
    d[1] = (-3.0 * y[0] - 10.0 * y[1] + 18.0 * y[2] - 6.0 * y[3] + y[4]) / 12.0
    d[-1] = (25.0 * y[-1] - 48.0 * y[-2] + 36.0 * y[-3] - 16.0 * y[-4] + 3.0 * y[-5]) / 12.0
    d[-2] = (3.0 * y[-1] + 10.0 * y[-2] - 18.0 * y[-3] + 6.0 * y[-4] - y[-5]) / 12.0
    return d / dx


def monotone_slopes(y, slopes, dx: float) -> np.ndarray:
    """Limit Hermite slopes so that each cell stays between its node values.

    Sufficient condition of Fritsch & Carlson (1980): slope/secant in [0, 3] on both
    sides of a node, zero slope at a local extremum. Keeps positive data positive.
    """
    y = np.asarray(y, dtype=np.float64)
    m = np.asarray(slopes, dtype=np.float64).copy()
    secant = np.diff(y) / dx
    left = np.concatenate([[secant[0]], secant])  # secant on each side of each node
    right = np.concatenate([secant, [secant[-1]]])
    same_sign = (left * right > 0.0) & (m * right > 0.0)
    bound = 3.0 * np.minimum(np.abs(left), np.abs(right))
    return np.where(same_sign, np.sign(m) * np.minimum(np.abs(m), bound), 0.0)


@ti.data_oriented
class HermiteTable:
    """Piecewise cubic Hermite y(x) on a uniform grid, read in Taichi scope.

    Parameters
    ----------
    x_min, dx : float
        First node and spacing of the uniform grid.
    values, slopes : (n,) arrays
        Node values y_j and node slopes dy/dx_j (n >= 2).
    integral_at_start : float
        Value of :meth:`integral` at x_min (an integration constant, e.g. h_th(s_min)).
    linear : bool
        Linear interpolation of ``value`` instead (slopes unused); ``integral`` and the
        derivatives are then not provided.

    Outside [x_min, x_max] every method evaluates at the clamped x (the caller checks
    ranges in Python scope).
    """

    def __init__(self, x_min, dx, values, slopes=None, integral_at_start=0.0, linear=False):
        values = np.asarray(values, dtype=np.float64)
        slopes = np.zeros_like(values) if slopes is None else np.asarray(slopes, np.float64)
        if values.ndim != 1 or len(values) < 2 or slopes.shape != values.shape:
            raise ValueError("HermiteTable needs 1-D values and slopes of equal length >= 2")
        if not (dx > 0.0 and np.all(np.isfinite(values)) and np.all(np.isfinite(slopes))):
            raise ValueError("HermiteTable needs dx > 0 and finite values and slopes")
        self.n = len(values)
        self.x_min = float(x_min)
        self.dx = float(dx)
        self.x_max = self.x_min + (self.n - 1) * self.dx
        self.linear = bool(linear)
        self.values, self.slopes = values, slopes
        # exact cell integrals of the cubic: dx (y0 + y1)/2 + dx^2 (m0 - m1)/12
        cells = dx * 0.5 * (values[:-1] + values[1:]) + dx**2 * (slopes[:-1] - slopes[1:]) / 12.0
        self.node_integrals = float(integral_at_start) + np.concatenate([[0.0], np.cumsum(cells)])
        # one field (value, slope, integral) per node: one upload kernel per table
        self._nodes = ti.field(float, shape=(self.n, 3))
        nodes = np.stack([values, slopes, self.node_integrals], axis=1)
        self._nodes.from_numpy(nodes.astype(float_dtype()))

    def __repr__(self):
        kind = "linear" if self.linear else "cubic Hermite"
        return f"HermiteTable({kind}, n={self.n}, x=[{self.x_min:.6g}, {self.x_max:.6g}])"

    @ti.func
    def _locate(self, x):
        """Cell index j and local coordinate t in [0, 1] of the clamped x."""
        u = (ti.min(ti.max(x, self.x_min), self.x_max) - self.x_min) / self.dx
        j = ti.min(ti.cast(ti.floor(u), ti.i32), self.n - 2)
        return j, u - j

    @ti.func
    def value(self, x):
        j, t = self._locate(x)
        y0, y1 = self._nodes[j, 0], self._nodes[j + 1, 0]
        result = y0 + t * (y1 - y0)
        if ti.static(not self.linear):
            m0, m1 = self.dx * self._nodes[j, 1], self.dx * self._nodes[j + 1, 1]
            t2 = t * t
            result = (
                (2.0 * t2 * t - 3.0 * t2 + 1.0) * y0
                + (t2 * t - 2.0 * t2 + t) * m0
                + (-2.0 * t2 * t + 3.0 * t2) * y1
                + (t2 * t - t2) * m1
            )
        return result

    @ti.func
    def derivative(self, x):
        j, t = self._locate(x)
        y0, y1 = self._nodes[j, 0], self._nodes[j + 1, 0]
        m0, m1 = self.dx * self._nodes[j, 1], self.dx * self._nodes[j + 1, 1]
        t2 = t * t
        return (
            (6.0 * t2 - 6.0 * t) * (y0 - y1)
            + (3.0 * t2 - 4.0 * t + 1.0) * m0
            + (3.0 * t2 - 2.0 * t) * m1
        ) / self.dx

    @ti.func
    def second_derivative(self, x):
        j, t = self._locate(x)
        y0, y1 = self._nodes[j, 0], self._nodes[j + 1, 0]
        m0, m1 = self.dx * self._nodes[j, 1], self.dx * self._nodes[j + 1, 1]
        return (
            (12.0 * t - 6.0) * (y0 - y1) + (6.0 * t - 4.0) * m0 + (6.0 * t - 2.0) * m1
        ) / (self.dx * self.dx)

    @ti.func
    def integral(self, x):
        """Integral of ``value`` from x_min to the clamped x, plus integral_at_start."""
        j, t = self._locate(x)
        y0, y1 = self._nodes[j, 0], self._nodes[j + 1, 0]
        m0, m1 = self.dx * self._nodes[j, 1], self.dx * self._nodes[j + 1, 1]
        t2 = t * t
        t3 = t2 * t
        t4 = t2 * t2
        return self._nodes[j, 2] + self.dx * (
            (0.5 * t4 - t3 + t) * y0
            + (0.25 * t4 - 2.0 * t3 / 3.0 + 0.5 * t2) * m0
            + (-0.5 * t4 + t3) * y1
            + (0.25 * t4 - t3 / 3.0) * m1
        )
