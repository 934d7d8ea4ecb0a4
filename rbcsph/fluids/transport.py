"""Transport properties mu(T) [Pa s] and lambda(T) [W/(m K)] (docs/physics.md §4.5).

Constants or tables along the isobar p0 (CoolProp feeds the tables elsewhere). Both
give ti.funcs ``viscosity(T)`` and ``conductivity(T)`` for the dissipative pair terms
and a NumPy ``evaluate(T)`` through one kernel that calls the same ti.funcs.
"""

import math

import numpy as np
import taichi as ti

from rbcsph.fluids.eos.base import as_kernel_arrays, check_range
from rbcsph.fluids.eos.interpolation import HermiteTable, local_cubic, monotone_slopes
from rbcsph.fluids.eos.interpolation import uniform_derivative

INTERPOLATIONS = ("cubic", "linear")


@ti.data_oriented
class TransportModel:
    """Base: ti.funcs ``viscosity(T)``, ``conductivity(T)``; Python ``evaluate(T)``.

    Attributes
    ----------
    temperature_range : tuple of float
        K; Python-scope ``evaluate`` raises ValueError outside it.
    """

    temperature_range = (0.0, math.inf)

    @ti.func
    def viscosity(self, T):
        raise NotImplementedError

    @ti.func
    def conductivity(self, T):
        raise NotImplementedError

    @ti.kernel
    def _transport_kernel(
        self, temperature: ti.types.ndarray(ndim=1), out: ti.types.ndarray(ndim=2)
    ):
        for i in range(temperature.shape[0]):
            out[i, 0] = self.viscosity(temperature[i])
            out[i, 1] = self.conductivity(temperature[i])

    def evaluate(self, temperature):
        """(mu [Pa s], lambda [W/(m K)]) at T [K], float64 arrays of the input's shape."""
        check_range(repr(self), "temperature", temperature, self.temperature_range)
        shape, (x,) = as_kernel_arrays(temperature)
        out = np.zeros((x.size, 2), dtype=x.dtype)
        if x.size:
            self._transport_kernel(x, out)
        out = out.astype(np.float64)
        return out[:, 0].reshape(shape), out[:, 1].reshape(shape)


@ti.data_oriented
class ConstantTransport(TransportModel):
    """Constant viscosity mu [Pa s] and conductivity lambda [W/(m K)]."""

    def __init__(self, viscosity, conductivity):
        if not (viscosity > 0.0 and conductivity > 0.0):
            raise ValueError(
                f"ConstantTransport: need viscosity, conductivity > 0, "
                f"got {viscosity}, {conductivity}"
            )
        self.viscosity_value = float(viscosity)
        self.conductivity_value = float(conductivity)

    def __repr__(self):
        return (f"ConstantTransport(mu={self.viscosity_value:g} Pa s, "
                f"lambda={self.conductivity_value:g} W/(m K))")

    @ti.func
    def viscosity(self, T):
        return ti.cast(self.viscosity_value, float)

    @ti.func
    def conductivity(self, T):
        return ti.cast(self.conductivity_value, float)


@ti.data_oriented
class TabulatedTransport(TransportModel):
    """mu(T), lambda(T) from samples, resampled onto a uniform grid in T.

    Parameters
    ----------
    temperature : (m,) array
        Increasing sample temperatures [K] (m >= 5; need not be uniform).
    viscosity, conductivity : (m,) arrays
        mu [Pa s] and lambda [W/(m K)] at the samples (> 0).
    n_nodes : int, optional
        Nodes of the uniform grid (default m); resampled with local cubics.
    interpolation : {"cubic", "linear"}
        Cubic Hermite with 4th-order slopes, limited so each cell stays between its node
        values (keeps mu, lambda > 0), or linear.

    The ti.funcs clamp T to the table; Python-scope ``evaluate`` raises outside it.
    """

    def __init__(self, temperature, viscosity, conductivity, n_nodes=None, interpolation="cubic"):
        if interpolation not in INTERPOLATIONS:
            raise ValueError(f"TabulatedTransport: interpolation must be one of {INTERPOLATIONS}")
        temperature = np.asarray(temperature, dtype=np.float64)
        samples = {"viscosity": viscosity, "conductivity": conductivity}
        samples = {k: np.asarray(v, dtype=np.float64) for k, v in samples.items()}
        m = len(temperature)
        if temperature.ndim != 1 or m < 5 or np.any(np.diff(temperature) <= 0.0):
            raise ValueError("TabulatedTransport: temperature must be >= 5 increasing samples")
        for label, values in samples.items():
            if values.shape != (m,) or not np.all(np.isfinite(values) & (values > 0.0)):
                raise ValueError(f"TabulatedTransport: {label} must be {m} finite values > 0")
        n = m if n_nodes is None else int(n_nodes)
        step = (temperature[-1] - temperature[0]) / (n - 1)
        grid = temperature[0] + step * np.arange(n)
        self.interpolation = interpolation
        self.temperature_range = (float(temperature[0]), float(temperature[-1]))
        tables = {}
        for label, values in samples.items():
            nodes = local_cubic(temperature, values, grid)
            nodes[[0, -1]] = values[[0, -1]]  # grid ends are sample ends
            if np.any(nodes <= 0.0):
                raise ValueError(f"TabulatedTransport: resampled {label} not > 0; add samples")
            slopes = monotone_slopes(nodes, uniform_derivative(nodes, step), step)
            linear = interpolation == "linear"
            tables[label] = HermiteTable(grid[0], step, nodes, slopes, linear=linear)
        self._viscosity, self._conductivity = tables["viscosity"], tables["conductivity"]
        self.n_nodes = n

    def __repr__(self):
        t0, t1 = self.temperature_range
        return (f"TabulatedTransport({self.interpolation}, n={self.n_nodes}, "
                f"T in [{t0:.6g}, {t1:.6g}] K)")

    @ti.func
    def viscosity(self, T):
        return self._viscosity.value(T)

    @ti.func
    def conductivity(self, T):
        return self._conductivity.value(T)
