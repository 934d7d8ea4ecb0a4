"""Isobaric EOS with an artificial sound speed (docs/physics.md §4.3).

The real fluid along the isobar p0 is a *law* of the specific entropy: rho_th(s),
T_th(s) and h_th(s) with dh_th/ds = T_th exactly. Off the isobar the artificial sound
speed c closes the model:

    e(rho, s) = h_th(s) - p0/rho + c^2 (ln(rho/rho_th(s)) + rho_th(s)/rho - 1),
    p = p0 + c^2 (rho - rho_th(s)),
    T = T_th(s) + c^2 rho_th'(s) (1/rho - 1/rho_th(s)),
    (dT/ds)_rho = T_th' + c^2 [rho_th'' (1/rho - 1/rho_th) + rho_th'^2 / rho_th^2].

At p = p0 it is the real fluid; buoyancy is rho_th(s_parcel) - rho_th(s_env) whatever c.
"""

import math

import numpy as np
import taichi as ti

from rbcsph.fluids.eos.base import EquationOfState, as_kernel_arrays, check_range, newton_tolerance
from rbcsph.fluids.eos.base import NEWTON_MAX_ITERATIONS

LAW_KEYS = ("entropy", "density", "density_ds", "density_ds2", "temperature",
            "temperature_ds", "enthalpy")
_SERIES_BELOW = 1e-2  # |x| where x - ln(1+x) switches to its series (10 terms suffice)


@ti.func
def _x_minus_log1p(x):
    """x - ln(1 + x) (>= 0); the series avoids cancellation for small x (f32 energies)."""
    result = x - ti.log(1.0 + x)
    if ti.abs(x) < _SERIES_BELOW:
        acc = ti.cast(0.0, float)  # Horner for sum_{k=2}^{10} (-1)^k x^k / k
        for m in ti.static(range(8, -1, -1)):
            acc = acc * x + ti.static((-1.0) ** m / (m + 2))
        result = x * x * acc
    return result


@ti.data_oriented
class IsobarLaw:
    """Base of the isobar laws: ti.funcs of s, a Python ``evaluate`` through one kernel.

    Subclasses implement ``density``, ``density_ds``, ``density_ds2``, ``temperature``,
    ``temperature_ds``, ``enthalpy`` (with d enthalpy/ds = temperature exactly) and
    ``entropy_guess(T)`` (start of the Newton inversion of T_th).
    """

    kind = "law"
    entropy_range = (-math.inf, math.inf)  # J/(kg K)
    temperature_range = (0.0, math.inf)  # K
    entropy_scale = 1.0  # J/(kg K), typical c_p

    @ti.func
    def entropy_from_temperature(self, T):
        """s with T_th(s) = T: Newton from ``entropy_guess``."""
        s = ti.cast(self.entropy_guess(T), float)
        for _ in range(NEWTON_MAX_ITERATIONS):
            step = (self.temperature(s) - T) / self.temperature_ds(s)
            s -= step
            if ti.abs(step) <= ti.static(newton_tolerance()) * (ti.abs(s) + self.entropy_scale):
                break
        return s

    @ti.kernel
    def _law_kernel(self, from_temperature: ti.i32, values: ti.types.ndarray(ndim=1),
                    out: ti.types.ndarray(ndim=2)):
        for i in range(values.shape[0]):
            s = values[i]
            if from_temperature:
                s = self.entropy_from_temperature(values[i])
            out[i, 0] = s
            out[i, 1] = self.density(s)
            out[i, 2] = self.density_ds(s)
            out[i, 3] = self.density_ds2(s)
            out[i, 4] = self.temperature(s)
            out[i, 5] = self.temperature_ds(s)
            out[i, 6] = self.enthalpy(s)

    def _run(self, from_temperature: bool, values) -> dict:
        """Unchecked evaluation (the ti.funcs clamp outside a table)."""
        shape, (x,) = as_kernel_arrays(values)
        out = np.zeros((x.size, len(LAW_KEYS)), dtype=x.dtype)
        if x.size:
            self._law_kernel(int(from_temperature), x, out)
        return {key: out[:, k].astype(np.float64).reshape(shape) for k, key in enumerate(LAW_KEYS)}

    def evaluate(self, entropy) -> dict:
        """rho_th, its first two s-derivatives, T_th, dT_th/ds, h_th at s [J/(kg K)]."""
        check_range(repr(self), "entropy", entropy, self.entropy_range)
        return self._run(False, entropy)

    def entropy_of_temperature(self, temperature) -> np.ndarray:
        """s [J/(kg K)] on the isobar where T_th(s) = temperature [K] (set-up helper)."""
        check_range(repr(self), "temperature", temperature, self.temperature_range)
        return self._run(True, temperature)["entropy"]


@ti.data_oriented
class LinearLaw(IsobarLaw):
    """Boussinesq limit: constant c_p, density linear in T (docs/physics.md §4.3).

    T_th = T0 exp(s/c_p), rho_th = rho0 (1 - alpha (T_th - T0)), h_th = c_p (T_th - T0),
    so s = 0 at T0 and rho_th > 0 bounds the valid entropy range.

    Parameters
    ----------
    density : float
        rho0 at the reference temperature [kg/m^3].
    expansion : float
        alpha, thermal expansion coefficient [1/K].
    heat_capacity : float
        c_p [J/(kg K)].
    reference_temperature : float
        T0 [K].
    """

    kind = "linear"

    def __init__(self, density, expansion, heat_capacity, reference_temperature):
        if not (density > 0.0 and heat_capacity > 0.0 and reference_temperature > 0.0):
            raise ValueError("LinearLaw: density, heat_capacity, reference_temperature must be > 0")
        self.reference_density = float(density)
        self.expansion = float(expansion)
        self.heat_capacity = float(heat_capacity)
        self.reference_temperature = float(reference_temperature)
        self.entropy_scale = self.heat_capacity
        if self.expansion != 0.0:
            # temperature at which rho_th vanishes
            t_zero = self.reference_temperature + 1.0 / self.expansion
            if self.expansion > 0.0:
                self.temperature_range = (0.0, t_zero)
            elif t_zero > 0.0:
                self.temperature_range = (t_zero, math.inf)
            low, high = self.temperature_range
            self.entropy_range = (-math.inf if low == 0.0 else self._entropy_numpy(low),
                                  math.inf if high == math.inf else self._entropy_numpy(high))

    def _entropy_numpy(self, temperature):
        return self.heat_capacity * math.log(temperature / self.reference_temperature)

    def __repr__(self):
        return (
            f"LinearLaw(rho0={self.reference_density:g} kg/m^3, alpha={self.expansion:g} 1/K, "
            f"cp={self.heat_capacity:g} J/(kg K), T0={self.reference_temperature:g} K)"
        )

    @ti.func
    def temperature(self, s):
        return self.reference_temperature * ti.exp(s / self.heat_capacity)

    @ti.func
    def temperature_ds(self, s):
        return self.temperature(s) / self.heat_capacity

    @ti.func
    def enthalpy(self, s):
        return self.heat_capacity * (self.temperature(s) - self.reference_temperature)

    @ti.func
    def density(self, s):
        heating = self.temperature(s) - self.reference_temperature
        return self.reference_density * (1.0 - self.expansion * heating)

    @ti.func
    def density_ds(self, s):
        return -self.reference_density * self.expansion * self.temperature_ds(s)

    @ti.func
    def density_ds2(self, s):
        return self.density_ds(s) / self.heat_capacity

    @ti.func
    def entropy_guess(self, T):
        return self.heat_capacity * ti.log(T / self.reference_temperature)

    @ti.func
    def entropy_from_temperature(self, T):
        return self.entropy_guess(T)  # exact


@ti.data_oriented
class IsobaricEOS(EquationOfState):
    """Real fluid on the isobar ``pressure`` plus an artificial sound speed (§4.3).

    Parameters
    ----------
    law : IsobarLaw
        rho_th(s), T_th(s), h_th(s) along the isobar (:class:`LinearLaw`, ``TableLaw``).
    pressure : float
        p0, the isobar's pressure [Pa] (also ``reference_pressure``).
    sound_speed : float
        Artificial c [m/s]; c^2 = (dp/drho)_s everywhere.

    Python-scope checks look at density and entropy only: T off the isobar may leave the
    law's temperature range slightly while s is inside the table.
    """

    checked_quantities = ("density", "entropy")

    def __init__(self, law: IsobarLaw, pressure, sound_speed):
        if not sound_speed > 0.0:
            raise ValueError(f"IsobaricEOS: sound_speed must be > 0, got {sound_speed}")
        self.law = law
        self.name = f"isobaric_{law.kind}"
        self.reference_pressure = float(pressure)  # p0 [Pa]
        self.artificial_sound_speed = float(sound_speed)  # c [m/s]
        self.sound_speed_sq_constant = self.artificial_sound_speed**2  # c^2 [m^2/s^2]
        self.entropy_range = law.entropy_range
        self.temperature_range = law.temperature_range
        self.entropy_scale = law.entropy_scale

    def __repr__(self):
        return (f"IsobaricEOS(p0={self.reference_pressure:g} Pa, "
                f"c={self.artificial_sound_speed:g} m/s, {self.law!r})")

    @ti.func
    def pressure(self, rho, s):
        return self.reference_pressure + self.sound_speed_sq_constant * (rho - self.law.density(s))

    @ti.func
    def temperature(self, rho, s):
        rho_th = self.law.density(s)
        return self.law.temperature(s) + self.sound_speed_sq_constant * self.law.density_ds(s) * (
            1.0 / rho - 1.0 / rho_th
        )

    @ti.func
    def temperature_ds(self, rho, s):
        rho_th = self.law.density(s)
        rho_th_ds = self.law.density_ds(s)
        return self.law.temperature_ds(s) + self.sound_speed_sq_constant * (
            self.law.density_ds2(s) * (1.0 / rho - 1.0 / rho_th) + (rho_th_ds / rho_th) ** 2
        )

    @ti.func
    def sound_speed_sq(self, rho, s):
        return ti.cast(self.sound_speed_sq_constant, float)

    @ti.func
    def energy(self, rho, s):
        # ln(rho/rho_th) + rho_th/rho - 1 = x - ln(1 + x) with x = rho_th/rho - 1
        compression = _x_minus_log1p(self.law.density(s) / rho - 1.0)
        return (self.law.enthalpy(s) - self.reference_pressure / rho
                + self.sound_speed_sq_constant * compression)

    @ti.func
    def density_from_pressure(self, p, s):
        return self.law.density(s) + (p - self.reference_pressure) / self.sound_speed_sq_constant

    @ti.func
    def entropy_guess(self, rho, T):
        return self.law.entropy_guess(T)  # on-isobar inverse; exact at rho = rho_th
