"""Common interface of the equations of state (docs/physics.md §4).

Every EOS gives, in Taichi scope, the thermodynamics of a fluid as functions of the
pair the entropic SPH evolves: density rho [kg/m^3] and *specific* entropy
s [J/(kg K)]. Energies are specific, e [J/kg]. The identities every EOS satisfies (and
tests check by finite differences):

    p = rho^2 (de/drho)_s,   T = (de/ds)_rho,   c^2 = (dp/drho)_s,   c_V = T / (dT/ds)_rho.

Python-scope helpers (:meth:`EquationOfState.evaluate`, ``entropy``, ``density``) run
one generic kernel that calls the very ti.funcs the solver calls.
"""

import math

import numpy as np
import taichi as ti

from rbcsph.config import runtime

NEWTON_MAX_ITERATIONS = 60  # quadratic convergence needs < 10 from the start guesses used
STATE_KEYS = (
    "density", "entropy", "pressure", "temperature",
    "sound_speed_sq", "energy", "heat_capacity_v",
)
EVALUATE_KEYS = ("pressure", "temperature", "sound_speed", "energy", "heat_capacity_v")
_MODE_STATE, _MODE_ENTROPY, _MODE_DENSITY = 0, 1, 2
_UNITS = {"density": "kg/m^3", "entropy": "J/(kg K)", "temperature": "K"}


def float_dtype():
    """NumPy dtype of the live Taichi default float (f64 when not set by the runtime)."""
    settings = runtime.current_settings()
    return np.float32 if settings is not None and settings.precision == "f32" else np.float64


def newton_tolerance() -> float:
    """Relative step size at which Newton iterations stop: 1e-12 in f64, 1e-6 in f32."""
    return 1e-6 if float_dtype() == np.float32 else 1e-12


def check_range(owner: str, quantity: str, values, bounds) -> None:
    """Raise ValueError naming the valid range if any of ``values`` lies outside ``bounds``."""
    values = np.asarray(values, dtype=np.float64)
    low, high = bounds
    bad = ~np.isfinite(values) | (values < low) | (values > high)
    if np.any(bad):
        worst = values[bad].flat[0]
        unit = _UNITS.get(quantity, "")
        raise ValueError(
            f"{owner}: {quantity} {worst:.8g} {unit} outside the valid range "
            f"[{low:.8g}, {high:.8g}] {unit} ({int(bad.sum())} of {values.size} values)"
        )


def as_kernel_arrays(*arrays):
    """Broadcast inputs and return (shape, flat contiguous arrays of the Taichi float)."""
    broadcast = np.broadcast_arrays(*[np.asarray(a, dtype=np.float64) for a in arrays])
    dtype = float_dtype()
    flat = [np.ascontiguousarray(a.ravel(), dtype=dtype) for a in broadcast]
    return broadcast[0].shape, flat


@ti.data_oriented
class EquationOfState:
    """Base class: Taichi-scope interface plus the Python-scope evaluation kernel.

    Subclasses implement the ti.funcs ``pressure``, ``temperature``, ``temperature_ds``
    (= (dT/ds)_rho), ``sound_speed_sq`` and ``energy``, and either override
    ``entropy_from_temperature`` / ``density_from_pressure`` with closed forms or supply
    start values ``entropy_guess`` / ``density_guess`` for the generic Newton iterations.

    Attributes
    ----------
    name : str
        Registry name (see :func:`rbcsph.fluids.eos.make_eos`).
    reference_pressure : float
        Pa; the constant the solver subtracts from p in the pressure force.
    temperature_range, density_range, entropy_range : tuple of float
        Where the model is valid; Python-scope calls raise ValueError outside.
    checked_quantities : tuple of str
        Which of density, entropy, temperature the Python-scope check looks at.
    entropy_scale : float
        J/(kg K), typical c_V; absolute floor of the Newton tolerance on s (s may be 0).
    """

    name = "equation_of_state"
    reference_pressure = 0.0
    temperature_range = (0.0, math.inf)
    density_range = (0.0, math.inf)
    entropy_range = (-math.inf, math.inf)
    checked_quantities = ("density", "entropy", "temperature")
    entropy_scale = 1.0

    # ---- Taichi-scope interface ------------------------------------------------------
    @ti.func
    def pressure(self, rho, s):
        """p [Pa] at density rho [kg/m^3] and specific entropy s [J/(kg K)]."""
        raise NotImplementedError

    @ti.func
    def temperature(self, rho, s):
        """T = (de/ds)_rho [K]."""
        raise NotImplementedError

    @ti.func
    def temperature_ds(self, rho, s):
        """(dT/ds)_rho [K^2 kg/J] (> 0 for a stable fluid)."""
        raise NotImplementedError

    @ti.func
    def sound_speed_sq(self, rho, s):
        """c^2 = (dp/drho)_s [m^2/s^2]."""
        raise NotImplementedError

    @ti.func
    def energy(self, rho, s):
        """Specific internal energy e [J/kg]."""
        raise NotImplementedError

    @ti.func
    def heat_capacity_v(self, rho, s):
        """c_V = T / (dT/ds)_rho [J/(kg K)]."""
        return self.temperature(rho, s) / self.temperature_ds(rho, s)

    @ti.func
    def entropy_from_temperature(self, rho, T):
        """s with temperature(rho, s) = T (default: Newton from ``entropy_guess``)."""
        return self._newton_entropy(rho, T, self.entropy_guess(rho, T))

    @ti.func
    def density_from_pressure(self, p, s):
        """rho with pressure(rho, s) = p (default: Newton from ``density_guess``)."""
        return self._newton_density(p, s, self.density_guess(p, s))

    @ti.func
    def _newton_entropy(self, rho, T, s_start):
        """Newton on T(rho, s) = T at fixed rho; dT/ds = T/c_V > 0."""
        s = ti.cast(s_start, float)
        for _ in range(NEWTON_MAX_ITERATIONS):
            step = (self.temperature(rho, s) - T) / self.temperature_ds(rho, s)
            s -= step
            if ti.abs(step) <= ti.static(newton_tolerance()) * (ti.abs(s) + self.entropy_scale):
                break
        return s

    @ti.func
    def _newton_density(self, p, s, rho_start):
        """Newton on p(rho, s) = p at fixed s; dp/drho = c^2 > 0."""
        rho = ti.cast(rho_start, float)
        for _ in range(NEWTON_MAX_ITERATIONS):
            step = (self.pressure(rho, s) - p) / self.sound_speed_sq(rho, s)
            rho -= step
            if ti.abs(step) <= ti.static(newton_tolerance()) * ti.abs(rho):
                break
        return rho

    @ti.func
    def entropy_guess(self, rho, T):
        """Start value of the Newton inversion of temperature."""
        raise NotImplementedError

    @ti.func
    def density_guess(self, p, s):
        """Start value of the Newton inversion of pressure."""
        raise NotImplementedError

    # ---- Python scope ----------------------------------------------------------------
    @ti.kernel
    def _state_kernel(
        self,
        mode: ti.i32,
        first: ti.types.ndarray(ndim=1),
        second: ti.types.ndarray(ndim=1),
        out: ti.types.ndarray(ndim=2),
    ):
        for i in range(first.shape[0]):
            rho = first[i]
            s = second[i]
            if mode == _MODE_ENTROPY:  # (rho, T) given
                s = self.entropy_from_temperature(first[i], second[i])
            elif mode == _MODE_DENSITY:  # (p, s) given
                rho = self.density_from_pressure(first[i], second[i])
            out[i, 0] = rho
            out[i, 1] = s
            out[i, 2] = self.pressure(rho, s)
            out[i, 3] = self.temperature(rho, s)
            out[i, 4] = self.sound_speed_sq(rho, s)
            out[i, 5] = self.energy(rho, s)
            out[i, 6] = self.heat_capacity_v(rho, s)

    def _solve(self, mode: int, first, second) -> dict:
        shape, (x, y) = as_kernel_arrays(first, second)
        out = np.zeros((x.size, len(STATE_KEYS)), dtype=x.dtype)
        if x.size:
            self._state_kernel(mode, x, y, out)
        columns = out.astype(np.float64).T
        state = {key: column.reshape(shape) for key, column in zip(STATE_KEYS, columns)}
        self.check_state(state)
        return state

    def check_state(self, state: dict) -> None:
        """Raise ValueError if a state is outside the validity ranges or unstable (c^2 <= 0)."""
        for quantity in self.checked_quantities:
            check_range(self.name, quantity, state[quantity], getattr(self, f"{quantity}_range"))
        c2 = state["sound_speed_sq"]
        if np.any(~(c2 > 0.0)):
            raise ValueError(f"{self.name}: c^2 = (dp/drho)_s <= 0 (mechanically unstable state)")

    def evaluate(self, density, entropy) -> dict:
        """Thermodynamic state at (rho, s) [kg/m^3, J/(kg K)] (inputs broadcast).

        Returns
        -------
        dict of float64 arrays: pressure [Pa], temperature [K], sound_speed [m/s],
        energy [J/kg], heat_capacity_v [J/(kg K)].
        """
        state = self._solve(_MODE_STATE, density, entropy)
        state["sound_speed"] = np.asarray(np.sqrt(state["sound_speed_sq"]))
        return {key: state[key] for key in EVALUATE_KEYS}

    def entropy(self, density, temperature) -> np.ndarray:
        """Specific entropy [J/(kg K)] at (rho [kg/m^3], T [K]) (inverse of temperature)."""
        state = self._solve(_MODE_ENTROPY, density, temperature)
        self._check_inverse("temperature", state["temperature"], temperature, 0.0)
        return state["entropy"]

    def density(self, pressure, entropy) -> np.ndarray:
        """Density [kg/m^3] at (p [Pa], s [J/(kg K)]) (inverse of pressure)."""
        state = self._solve(_MODE_DENSITY, pressure, entropy)
        # p can be a small difference of large terms (liquids): compare against rho c^2
        stiffness = state["density"] * state["sound_speed_sq"]
        self._check_inverse("pressure", state["pressure"], pressure, stiffness)
        return state["density"]

    def _check_inverse(self, quantity, reached, wanted, scale) -> None:
        """Raise if a Newton inversion stopped short (non-monotone or clamped model)."""
        tolerance = 1e3 * newton_tolerance()
        miss = np.abs(reached - wanted) > tolerance * (np.abs(wanted) + scale)
        if np.any(miss):
            raise ValueError(
                f"{self.name}: no state reproduces the given {quantity} "
                f"(e.g. {np.broadcast_to(wanted, miss.shape)[miss].flat[0]:.8g}); "
                f"outside the model's range?"
            )
