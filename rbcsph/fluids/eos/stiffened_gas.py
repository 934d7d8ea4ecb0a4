"""Stiffened gas, thesis eqs (3.1)-(3.5), written with specific entropy (docs/physics.md §4.1).

The thesis writes (3.1) with the entropy *density* (per volume), so its exponent is
s/(c_V rho); with the specific entropy s used here the exponent is s/c_V.
"""

import taichi as ti

from rbcsph.fluids.eos.base import EquationOfState


@ti.data_oriented
class StiffenedGas(EquationOfState):
    r"""Stiffened-gas EOS about a reference state (rho_0, p_0, c_0) at s = 0.

    With F(rho, s) = (rho/rho_0)^(gamma-1) exp(s/c_V) and the stiffness
    B = (rho_0 c_0^2 - gamma p_0)/gamma [Pa]:

        e   = c_0^2/(gamma (gamma-1)) F + B/rho                    (3.1, per mass)
        p   = rho c_0^2/gamma F - B                                (3.2)
        T   = c_0^2/(c_V gamma (gamma-1)) F = T_0 F                (3.3)
        c^2 = c_0^2 F,   c_V constant.

    At (rho_0, s = 0): p = p_0, T = T_0 = c_0^2/(c_V gamma (gamma-1)), c = c_0.

    Parameters
    ----------
    density : float
        rho_0, reference density [kg/m^3].
    pressure : float
        p_0, reference pressure [Pa].
    sound_speed : float
        c_0, sound speed at the reference state [m/s].
    gamma : float
        c_P / c_V (> 1).
    heat_capacity_v : float
        c_V, specific heat at constant volume [J/(kg K)].
    """

    name = "stiffened_gas"

    def __init__(self, density, pressure, sound_speed, gamma, heat_capacity_v):
        for label, value in (("density", density), ("sound_speed", sound_speed),
                             ("heat_capacity_v", heat_capacity_v)):
            if not value > 0.0:
                raise ValueError(f"StiffenedGas: {label} must be > 0, got {value}")
        if not gamma > 1.0:
            raise ValueError(f"StiffenedGas: gamma must be > 1, got {gamma}")
        self.reference_density = float(density)  # rho_0 [kg/m^3]
        self.reference_pressure = float(pressure)  # p_0 [Pa]
        self.reference_sound_speed = float(sound_speed)  # c_0 [m/s]
        self.gamma = float(gamma)
        self.isochoric_heat_capacity = float(heat_capacity_v)  # c_V [J/(kg K)]
        self.stiffness = (self.reference_density * self.reference_sound_speed**2
                          - self.gamma * self.reference_pressure) / self.gamma  # B [Pa]
        self.reference_temperature = self.reference_sound_speed**2 / (
            self.isochoric_heat_capacity * self.gamma * (self.gamma - 1.0)
        )  # T_0 [K]
        self.entropy_scale = self.isochoric_heat_capacity

    def __repr__(self):
        return (
            f"StiffenedGas(rho0={self.reference_density:g} kg/m^3, "
            f"p0={self.reference_pressure:g} Pa, c0={self.reference_sound_speed:g} m/s, "
            f"gamma={self.gamma:g}, cV={self.isochoric_heat_capacity:g} J/(kg K), "
            f"T0={self.reference_temperature:.6g} K)"
        )

    @ti.func
    def _thermal_factor(self, rho, s):
        """F = (rho/rho_0)^(gamma-1) exp(s/c_V) (dimensionless)."""
        return ti.pow(rho / self.reference_density, self.gamma - 1.0) * ti.exp(
            s / self.isochoric_heat_capacity
        )

    @ti.func
    def pressure(self, rho, s):
        c0_sq = self.reference_sound_speed**2
        return rho * c0_sq / self.gamma * self._thermal_factor(rho, s) - self.stiffness

    @ti.func
    def temperature(self, rho, s):
        return self.reference_temperature * self._thermal_factor(rho, s)

    @ti.func
    def temperature_ds(self, rho, s):
        return self.temperature(rho, s) / self.isochoric_heat_capacity

    @ti.func
    def heat_capacity_v(self, rho, s):
        return ti.cast(self.isochoric_heat_capacity, float)  # exact, no division

    @ti.func
    def sound_speed_sq(self, rho, s):
        return self.reference_sound_speed**2 * self._thermal_factor(rho, s)

    @ti.func
    def energy(self, rho, s):
        c0_sq = self.reference_sound_speed**2
        return (c0_sq / (self.gamma * (self.gamma - 1.0)) * self._thermal_factor(rho, s)
                + self.stiffness / rho)

    @ti.func
    def entropy_from_temperature(self, rho, T):
        """Closed form of (3.3): s = c_V ln(T / (T_0 (rho/rho_0)^(gamma-1)))."""
        compression = ti.pow(rho / self.reference_density, self.gamma - 1.0)
        return self.isochoric_heat_capacity * ti.log(T / (self.reference_temperature * compression))

    @ti.func
    def density_from_pressure(self, p, s):
        """Closed form of (3.2): p + B = (rho_0 c_0^2/gamma) (rho/rho_0)^gamma exp(s/c_V)."""
        rho0_c0_sq = self.reference_density * self.reference_sound_speed**2
        thermal = ti.exp(s / self.isochoric_heat_capacity)
        ratio = (p + self.stiffness) * self.gamma / (rho0_c0_sq * thermal)
        return self.reference_density * ti.pow(ratio, 1.0 / self.gamma)
