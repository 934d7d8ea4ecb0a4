"""Tabulated isobar law for :class:`rbcsph.fluids.eos.IsobaricEOS` (docs/physics.md §4.3).

The isobar is stored on a uniform grid in s (O(1) lookup in a ti.func) as cubic
Hermite pieces chosen to be thermodynamically consistent:

* T_th(s): node values and slopes dT/ds = T/c_p;
* h_th(s): the exact integral of that cubic, so dh_th/ds = T_th to round-off;
* rho_th(s): a cubic Hermite; rho_th' and rho_th'' are the exact derivatives of it.

CoolProp feeding (helium) builds on :meth:`TableLaw.from_isobar` elsewhere.
"""

import numpy as np
import taichi as ti

from rbcsph.fluids.eos.interpolation import HermiteTable, cumulative_integral, hermite, local_cubic
from rbcsph.fluids.eos.interpolation import uniform_derivative
from rbcsph.fluids.eos.isobaric import IsobarLaw

MIN_NODES = 5  # the 4th-order slope stencils need 5 nodes


def _as_positive_array(label: str, values, n: int | None = None) -> np.ndarray:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim != 1 or (n is not None and len(array) != n):
        raise ValueError(f"TableLaw: {label} must be a 1-D array of length {n}")
    if not np.all(np.isfinite(array) & (array > 0.0)):
        raise ValueError(f"TableLaw: {label} must be finite and > 0")
    return array


@ti.data_oriented
class TableLaw(IsobarLaw):
    """Isobar rho_th(s), T_th(s), h_th(s) on a uniform entropy grid.

    Parameters
    ----------
    entropy_min, entropy_step : float
        First node and spacing of the uniform grid in s [J/(kg K)].
    temperature, density, heat_capacity_p : (n,) arrays
        T [K], rho [kg/m^3], c_p [J/(kg K)] on the isobar at the nodes (n >= 5).
    density_ds : (n,) array, optional
        (d rho/ds)_p at the nodes [kg^2 K/(m^3 J)] (= -rho alpha T/c_p); default a
        4th-order finite difference of ``density``.
    enthalpy_min : float
        h_th at entropy_min [J/kg] (the energy's zero; irrelevant for dynamics).

    Outside [entropy_min, entropy_max] the ti.funcs clamp s (frozen end properties);
    Python-scope calls raise ValueError naming the range.
    """

    kind = "table"

    def __init__(self, entropy_min, entropy_step, temperature, density, heat_capacity_p,
                 density_ds=None, enthalpy_min=0.0):
        temperature = _as_positive_array("temperature", temperature)
        n = len(temperature)
        if n < MIN_NODES or not entropy_step > 0.0:
            raise ValueError(f"TableLaw: need >= {MIN_NODES} nodes and entropy_step > 0")
        if np.any(np.diff(temperature) <= 0.0):
            raise ValueError("TableLaw: temperature must increase with entropy (c_p > 0)")
        density = _as_positive_array("density", density, n)
        heat_capacity_p = _as_positive_array("heat_capacity_p", heat_capacity_p, n)
        if density_ds is None:
            density_ds = uniform_derivative(density, entropy_step)
        density_ds = np.asarray(density_ds, dtype=np.float64)
        self.n_nodes = n
        self.entropy = float(entropy_min) + float(entropy_step) * np.arange(n)  # node s
        self.entropy_range = (float(self.entropy[0]), float(self.entropy[-1]))
        self.temperature_range = (float(temperature[0]), float(temperature[-1]))
        self.entropy_scale = float(np.mean(heat_capacity_p))
        self.heat_capacity_p = heat_capacity_p
        # T_th with slopes T/c_p; its integral is h_th
        self._temperature = HermiteTable(
            entropy_min, entropy_step, temperature, temperature / heat_capacity_p,
            integral_at_start=enthalpy_min,
        )
        self._density = HermiteTable(entropy_min, entropy_step, density, density_ds)
        # uniform-in-T table of s for the Newton start of T_th^{-1} (linear is enough)
        t_grid = np.linspace(temperature[0], temperature[-1], n)
        s_of_t = np.clip(local_cubic(temperature, self.entropy, t_grid), *self.entropy_range)
        self._entropy_of_t = HermiteTable(t_grid[0], t_grid[1] - t_grid[0], s_of_t, linear=True)

    @classmethod
    def from_isobar(cls, temperature, density, heat_capacity_p, entropy=None, n_nodes=None,
                    enthalpy_min=0.0) -> "TableLaw":
        """Resample isobar data at (possibly non-uniform) temperatures onto a uniform s grid.

        Parameters
        ----------
        temperature, density, heat_capacity_p : (m,) arrays
            Isobar samples: T increasing [K], rho [kg/m^3], c_p [J/(kg K)].
        entropy : (m,) array, optional
            s at the samples [J/(kg K)]; default s = int c_p/T dT from the first sample
            (4th-order quadrature in ln T), i.e. s = 0 at temperature[0].
        n_nodes : int, optional
            Nodes of the uniform grid (default m).

        Resampling is O(ds^4) (T: Hermite with slopes T/c_p; rho, c_p: local cubics),
        so the table keeps 4th-order accuracy.
        """
        temperature = _as_positive_array("temperature", temperature)
        m = len(temperature)
        if m < MIN_NODES or np.any(np.diff(temperature) <= 0.0):
            raise ValueError(f"TableLaw: need >= {MIN_NODES} increasing temperatures")
        density = _as_positive_array("density", density, m)
        heat_capacity_p = _as_positive_array("heat_capacity_p", heat_capacity_p, m)
        if entropy is None:
            # c_p varies slowly in ln T, so integrate s = int c_p d(ln T) (exact for constant c_p)
            entropy = cumulative_integral(np.log(temperature), heat_capacity_p)
        entropy = np.asarray(entropy, dtype=np.float64)
        if entropy.shape != (m,) or np.any(np.diff(entropy) <= 0.0):
            raise ValueError("TableLaw: entropy must increase along the isobar")
        n = m if n_nodes is None else int(n_nodes)
        step = (entropy[-1] - entropy[0]) / (n - 1)
        grid = entropy[0] + step * np.arange(n)
        # T with its exact slopes T/c_p; rho and c_p by local cubics
        resampled_t = hermite(entropy, temperature, temperature / heat_capacity_p, grid)
        resampled_t[[0, -1]] = temperature[[0, -1]]  # the grid ends are the sample ends
        resampled_rho = local_cubic(entropy, density, grid)
        resampled_cp = local_cubic(entropy, heat_capacity_p, grid)
        return cls(grid[0], step, resampled_t, resampled_rho, resampled_cp,
                   enthalpy_min=enthalpy_min)

    def __repr__(self):
        (s0, s1), (t0, t1) = self.entropy_range, self.temperature_range
        return (f"TableLaw(n={self.n_nodes}, s in [{s0:.6g}, {s1:.6g}] J/(kg K), "
                f"T in [{t0:.6g}, {t1:.6g}] K)")

    @ti.func
    def temperature(self, s):
        return self._temperature.value(s)

    @ti.func
    def temperature_ds(self, s):
        return self._temperature.derivative(s)

    @ti.func
    def enthalpy(self, s):
        return self._temperature.integral(s)

    @ti.func
    def density(self, s):
        return self._density.value(s)

    @ti.func
    def density_ds(self, s):
        return self._density.derivative(s)

    @ti.func
    def density_ds2(self, s):
        return self._density.second_derivative(s)

    @ti.func
    def entropy_guess(self, T):
        return self._entropy_of_t.value(T)
