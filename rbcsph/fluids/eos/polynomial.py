"""Polynomial fits e(rho, s), thesis eqs (3.6)-(3.7) and Table 3.2 (docs/physics.md §4.2).

e(rho, s) = sum_{i+j <= order} c_ij rho^i s^j with specific e [J/kg] and s [J/(kg K)].
The thesis's quadratic is the order-2 case; a cubic (``--order 3``) is the same class.
"""

import math

import numpy as np
import taichi as ti

from rbcsph.fluids.eos.base import EquationOfState

# thesis Table 3.2 (HEPAK helium about T = 5 K, p = 1e5 Pa); names as in (3.6)
THESIS_HELIUM = dict(
    e0=8.4539e4, a=-1.4338e1, b=-2.6828e3, c=3.7663e-1, d=-1.2070e1, e_ss=7.7031e-4
)
THESIS_REFERENCE_DENSITY = 11.78  # kg/m^3, helium at 5 K, 1e5 Pa
THESIS_REFERENCE_TEMPERATURE = 5.0  # K
# Assumed validity box: the thesis gives no sampling ranges ("T ~ 5 K, P ~ 1e5 Pa").
THESIS_TEMPERATURE_RANGE = (4.75, 5.25)  # K
THESIS_DENSITY_RANGE = (10.5, 13.0)  # kg/m^3


def _falling_factorial(n: int, k: int) -> int:
    result = 1
    for m in range(k):
        result *= n - m
    return result


@ti.func
def _ipow(x, n: ti.template()):
    """x^n for a compile-time integer n >= 0 (unrolled products, exact for n = 0, 1)."""
    result = ti.cast(1.0, float)
    for _ in ti.static(range(n)):
        result *= x
    return result


@ti.data_oriented
class PolynomialFit(EquationOfState):
    """EOS from a polynomial e(rho, s) = sum c_ij rho^i s^j (docs/physics.md §4.2).

    T = de/ds, p = rho^2 de/drho, c^2 = dp/drho = 2 rho e_rho + rho^2 e_rhorho,
    c_V = T / (d^2e/ds^2).

    Parameters
    ----------
    coefficients : dict[(int, int), float]
        c_ij in SI units (J/kg per (kg/m^3)^i (J/(kg K))^j).
    order : int, optional
        Maximum i + j (default: the highest degree present).
    reference_density, reference_entropy : float
        Reference state [kg/m^3, J/(kg K)]: its pressure is ``reference_pressure`` and it
        starts the Newton iterations.
    temperature_range, density_range : tuple of float
        Validity box of the fit [K], [kg/m^3]; Python-scope calls raise outside it.
    """

    name = "polynomial_fit"

    def __init__(self, coefficients, order=None, *, reference_density, reference_entropy,
                 temperature_range=(0.0, math.inf), density_range=(0.0, math.inf)):
        terms = {}
        for key, value in dict(coefficients).items():
            i, j = (int(k) for k in key)
            if i < 0 or j < 0 or (i, j) != tuple(key):
                raise ValueError(f"PolynomialFit: exponents must be integers >= 0, got {key}")
            terms[(i, j)] = float(value)
        degree = max(i + j for i, j in terms)
        self.order = degree if order is None else int(order)
        if degree > self.order:
            raise ValueError(f"PolynomialFit: a term of degree {degree} exceeds order {self.order}")
        self.coefficients = {key: terms[key] for key in sorted(terms)}
        if self.order <= 2 and self.coefficients.get((0, 2), 0.0) == 0.0:
            raise ValueError("PolynomialFit: order-2 fit needs c_02 != 0 (else c_V is infinite)")
        coefficient = self.coefficients.get
        self._linear_temperature = (coefficient((0, 1), 0.0), coefficient((1, 1), 0.0),
                                    coefficient((0, 2), 0.0))  # T = c01 + c11 rho + 2 c02 s
        # (i - di, j - dj, c_ij * i!/(i-di)! * j!/(j-dj)!) for each derivative used
        self._derivative_terms = {
            (di, dj): tuple(
                (i - di, j - dj, c * _falling_factorial(i, di) * _falling_factorial(j, dj))
                for (i, j), c in self.coefficients.items()
                if i >= di and j >= dj and c != 0.0
            )
            for di, dj in ((0, 0), (1, 0), (2, 0), (0, 1), (0, 2))
        }
        self.reference_density = float(reference_density)
        self.reference_entropy = float(reference_entropy)
        self.temperature_range = tuple(float(t) for t in temperature_range)
        self.density_range = tuple(float(r) for r in density_range)
        rho, s = self.reference_density, self.reference_entropy
        self.reference_temperature = self.derivative_numpy(rho, s, 0, 1)
        self.reference_pressure = rho**2 * self.derivative_numpy(rho, s, 1, 0)
        # c_V at the reference state: the entropy scale of the Newton tolerance
        self.entropy_scale = abs(self.reference_temperature / self.derivative_numpy(rho, s, 0, 2))

    def __repr__(self):
        return (
            f"{type(self).__name__}(order={self.order}, {len(self.coefficients)} terms, "
            f"rho_ref={self.reference_density:g} kg/m^3, "
            f"s_ref={self.reference_entropy:.6g} J/(kg K), "
            f"T in {self.temperature_range} K, rho in {self.density_range} kg/m^3)"
        )

    def derivative_numpy(self, rho, s, di: int, dj: int):
        """d^(di+dj) e / drho^di ds^dj in NumPy (set-up and reference values)."""
        rho, s = np.asarray(rho, dtype=np.float64), np.asarray(s, dtype=np.float64)
        return sum(c * rho**i * s**j for i, j, c in self._derivative_terms[di, dj]) + 0.0 * rho * s

    @ti.func
    def _derivative(self, rho, s, di: ti.template(), dj: ti.template()):
        terms = ti.static(self._derivative_terms[di, dj])
        total = ti.cast(0.0, float)
        for k in ti.static(range(len(terms))):
            i, j, c = ti.static(terms[k])
            total += c * _ipow(rho, i) * _ipow(s, j)
        return total

    @ti.func
    def energy(self, rho, s):
        return self._derivative(rho, s, 0, 0)

    @ti.func
    def temperature(self, rho, s):
        return self._derivative(rho, s, 0, 1)

    @ti.func
    def temperature_ds(self, rho, s):
        return self._derivative(rho, s, 0, 2)

    @ti.func
    def pressure(self, rho, s):
        return rho * rho * self._derivative(rho, s, 1, 0)

    @ti.func
    def sound_speed_sq(self, rho, s):
        # (3.7) prints this as c; it is c^2 = dp/drho|_s
        e_rho = self._derivative(rho, s, 1, 0)
        return 2.0 * rho * e_rho + rho * rho * self._derivative(rho, s, 2, 0)

    @ti.func
    def entropy_guess(self, rho, T):
        return self.reference_entropy

    @ti.func
    def density_guess(self, p, s):
        return self.reference_density

    @ti.func
    def entropy_from_temperature(self, rho, T):
        s = ti.cast(0.0, float)
        if ti.static(self.order <= 2):
            # T = c_01 + c_11 rho + 2 c_02 s is linear in s
            c01, c11, c02 = ti.static(self._linear_temperature)
            s = (T - c01 - c11 * rho) / (2.0 * c02)
        else:
            s = self._newton_entropy(rho, T, self.entropy_guess(rho, T))
        return s


@ti.data_oriented
class QuadraticFit(PolynomialFit):
    """Thesis quadratic fit (3.6): e = e0 + a s + b rho + c s rho + d rho^2 + e_ss s^2.

    ``a, b, c, d, e_ss`` are the thesis's alpha, beta, gamma, delta, epsilon; then
    T = a + c rho + 2 e_ss s, p = rho^2 (b + c s + 2 d rho),
    c^2 = 2 rho (b + c s + 2 d rho) + 2 d rho^2, c_V = T / (2 e_ss)  (3.7).
    Other keyword arguments as :class:`PolynomialFit`.
    """

    name = "quadratic_fit"

    def __init__(self, e0, a, b, c, d, e_ss, **kwargs):
        self.thesis_coefficients = dict(e0=e0, a=a, b=b, c=c, d=d, e_ss=e_ss)
        coefficients = {(0, 0): e0, (0, 1): a, (1, 0): b, (1, 1): c, (2, 0): d, (0, 2): e_ss}
        super().__init__(coefficients, order=2, **kwargs)

    @classmethod
    def thesis_helium(cls) -> "QuadraticFit":
        """Table 3.2 preset, reference state rho = 11.78 kg/m^3 at T = 5 K.

        Its entropy, s = (5 K - a - c rho)/(2 e_ss) = 9672.27 J/(kg K), is HEPAK's
        (third-law) entropy scale (Sackur-Tetrode gives 1.03e4 for the ideal gas);
        CoolProp's helium is 6213.7 J/(kg K) there. The fit's pressure at this state is
        9.377e4 Pa (-6 %, inside the thesis's 6.1 % maximum pressure error); p = 1e5 Pa
        at rho = 11.78 would need s = 9791 J/(kg K), where T = 5.18 K. Note the fit's
        5 K isotherm has a pressure maximum (dp/drho)_T = 0 at rho = 11.73 kg/m^3: its
        isothermal compressibility, c_p and expansion coefficient diverge near this
        state although c^2 = (dp/drho)_s = 1.26e4 m^2/s^2 stays positive.
        """
        rho = THESIS_REFERENCE_DENSITY
        k = THESIS_HELIUM
        s_ref = (THESIS_REFERENCE_TEMPERATURE - k["a"] - k["c"] * rho) / (2.0 * k["e_ss"])
        return cls(**k, reference_density=rho, reference_entropy=s_ref,
                   temperature_range=THESIS_TEMPERATURE_RANGE, density_range=THESIS_DENSITY_RANGE)

    def __repr__(self):
        k = ", ".join(f"{name}={value:.5g}" for name, value in self.thesis_coefficients.items())
        return (
            f"QuadraticFit({k}; T in {self.temperature_range} K, "
            f"rho in {self.density_range} kg/m^3)"
        )
