"""From a case to the fluid model: EOS, transport, and the numbers of RBC
(physics.md §4, §7).

    Ra = g alpha dT L^3 / (nu kappa),  Pr = nu / kappa,  kappa = lambda / (rho c_p),
    U_ff = sqrt(g alpha dT L),  t_ff = L / U_ff,  t_kappa = L^2 / kappa.

alpha, c_p and rho are those of the fluid at the mean plate temperature on the
reference isobar; for the linear law they are its parameters, for helium they
come from the CoolProp tables (rbcsph.fluids.helium), for other EOS they are measured
from the EOS itself by finite differences along the isobar.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rbcsph.fluids.eos import IsobaricEOS, LinearLaw, QuadraticFit, StiffenedGas
from rbcsph.fluids.transport import ConstantTransport

CONTRAST_KEYS = ("density", "viscosity", "conductivity", "heat_capacity_p", "expansion")


class FluidError(ValueError):
    """A case whose fluid cannot be built; ``key`` names the offending case key."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key = key
        self.message = message


@dataclass(frozen=True)
class FluidModel:
    """The fluid of a case and its characteristic numbers (SI units)."""

    eos: object
    transport: object
    reference_pressure: float  # Pa, at mid-height
    mean_temperature: float  # K
    temperature_difference: float  # K
    density: float  # kg/m^3 at (p_ref, T_mean)
    expansion: float  # 1/K
    heat_capacity_p: float  # J/(kg K)
    viscosity: float  # Pa s
    conductivity: float  # W/(m K)
    gravity: float  # m/s^2
    height: float  # m
    sound_speed: float  # m/s, the (artificial or physical) c at the reference state
    background_pressure: float  # Pa
    # {property: {"hot", "cold", "ratio"}} at the plates (see _property_contrasts)
    property_contrasts: dict = field(default_factory=dict, compare=False, hash=False)

    @property
    def kinematic_viscosity(self) -> float:
        return self.viscosity / self.density

    @property
    def diffusivity(self) -> float:
        return self.conductivity / (self.density * self.heat_capacity_p)

    @property
    def rayleigh(self) -> float:
        nu_kappa = self.kinematic_viscosity * self.diffusivity
        return self.gravity * self.expansion * self.temperature_difference * self.height**3 / nu_kappa

    @property
    def prandtl(self) -> float:
        return self.kinematic_viscosity / self.diffusivity

    @property
    def free_fall_velocity(self) -> float:
        return math.sqrt(self.gravity * self.expansion * self.temperature_difference * self.height)

    @property
    def free_fall_time(self) -> float:
        u = self.free_fall_velocity
        return self.height / u if u > 0 else math.inf

    @property
    def diffusion_time(self) -> float:
        return self.height**2 / self.diffusivity

    def summary(self) -> dict:
        return {
            "rayleigh": self.rayleigh,
            "prandtl": self.prandtl,
            "density": self.density,
            "expansion": self.expansion,
            "heat_capacity_p": self.heat_capacity_p,
            "viscosity": self.viscosity,
            "conductivity": self.conductivity,
            "kinematic_viscosity": self.kinematic_viscosity,
            "diffusivity": self.diffusivity,
            "free_fall_velocity": self.free_fall_velocity,
            "free_fall_time": self.free_fall_time,
            "diffusion_time": self.diffusion_time,
            "sound_speed": self.sound_speed,
            "background_pressure": self.background_pressure,
            "mean_temperature": self.mean_temperature,
            "temperature_difference": self.temperature_difference,
            "property_contrasts": self.property_contrasts,
        }


def _check_plates(case, temperature_range) -> None:
    """Both plate temperatures inside the EOS's range (a user error, not a crash)."""
    low, high = temperature_range
    for key, value in (("plates.t_hot", case.plates.t_hot), ("plates.t_cold", case.plates.t_cold)):
        if not low < value < high:
            raise FluidError(key, f"{value:g} K is outside the range of the {case.fluid.eos} EOS ({low:g}, {high:g}) K")


def isobaric_state(eos, pressure: float, temperature: float) -> tuple[float, float]:
    """(rho, s) of the EOS at (p, T), by secant iteration on rho."""

    def pressure_error(rho):
        s = float(eos.entropy(np.array([rho]), np.array([temperature]))[0])
        return float(eos.evaluate(np.array([rho]), np.array([s]))["pressure"][0]) - pressure, s

    rho0 = getattr(eos, "reference_density", None) or 1.0
    a, b = rho0, rho0 * 1.001
    fa, _ = pressure_error(a)
    for _ in range(60):
        fb, s = pressure_error(b)
        if fb == fa:
            break
        a, b, fa = b, b - fb * (b - a) / (fb - fa), fb
        if abs(b - a) <= 1e-14 * abs(b):
            break
    _, s = pressure_error(b)
    return b, s


def isobaric_coefficients(eos, pressure: float, temperature: float) -> tuple[float, float, float]:
    """(rho, alpha, c_p) at (p, T) by central differences along the isobar."""
    step = 1e-4 * temperature
    rho, _ = isobaric_state(eos, pressure, temperature)
    rho_hi, s_hi = isobaric_state(eos, pressure, temperature + step)
    rho_lo, s_lo = isobaric_state(eos, pressure, temperature - step)
    expansion = -(rho_hi - rho_lo) / (2 * step) / rho
    heat_capacity = temperature * (s_hi - s_lo) / (2 * step)
    return rho, expansion, heat_capacity


def _linear(case, t_mean, delta_t):
    f = case.fluid
    t0 = f.reference_temperature or t_mean
    law = LinearLaw(density=f.density, expansion=f.expansion, heat_capacity=f.heat_capacity, reference_temperature=t0)
    density = f.density * (1.0 - f.expansion * (t_mean - t0))
    return law, density, f.expansion, f.heat_capacity


def build_fluid(case) -> FluidModel:
    """EOS, transport and characteristic numbers of ``case`` (raises FluidError)."""
    f, n = case.fluid, case.numerics
    t_hot, t_cold = case.plates.t_hot, case.plates.t_cold
    t_mean, delta_t = 0.5 * (t_hot + t_cold), t_hot - t_cold
    height, gravity = case.cell.height, f.gravity
    tables = None  # CoolProp tables (helium only)
    if f.eos == "linear":
        law, density, expansion, heat_capacity = _linear(case, t_mean, delta_t)
        _check_plates(case, law.temperature_range)
        eos_factory = lambda c: IsobaricEOS(law, pressure=f.pressure, sound_speed=c)
        reference_pressure = f.pressure
    elif f.eos == "stiffened_gas":
        g = f.stiffened_gas
        if n.sound_speed is not None:
            raise FluidError("numerics.sound_speed", "the stiffened gas has its own sound speed (fluid.stiffened_gas.sound_speed)")
        eos = StiffenedGas(density=g.density, pressure=g.pressure, sound_speed=g.sound_speed, gamma=g.gamma,
                           heat_capacity_v=g.heat_capacity_v)  # fmt: skip
        reference_pressure = g.pressure
        _check_plates(case, eos.temperature_range)
        density, expansion, heat_capacity = isobaric_coefficients(eos, reference_pressure, t_mean)
        eos_factory = lambda c: eos
    elif f.eos == "quadratic_fit":
        if f.quadratic_fit.coefficients_file is not None:  # from `rbcsph fit-eos --save` (any order)
            eos = _fit_from_file(f.quadratic_fit.coefficients_file)
        else:
            eos = QuadraticFit.thesis_helium()
        reference_pressure = eos.reference_pressure
        _check_plates(case, eos.temperature_range)
        density, expansion, heat_capacity = isobaric_coefficients(eos, reference_pressure, t_mean)
        eos_factory = lambda c: eos
    else:  # helium: CoolProp tables along the isobar p0 (physics.md §4.3)
        tables = helium_tables(case)
        law = tables.law()
        _check_plates(case, law.temperature_range)
        mean_state = tables.evaluate(t_mean)
        density, expansion, heat_capacity = (float(mean_state[k]) for k in ("density", "expansion", "heat_capacity_p"))
        eos_factory = lambda c: IsobaricEOS(law, pressure=f.pressure, sound_speed=c)
        reference_pressure = f.pressure
    if not (expansion > 0 and heat_capacity > 0):
        raise FluidError("fluid.eos", f"alpha = {expansion:.3g} 1/K, c_p = {heat_capacity:.3g} J/(kg K) at the mean state: no buoyancy")
    if f.eos == "helium" and f.viscosity is None:  # mu(T), lambda(T) from the same tables
        transport = tables.transport()
        viscosity, conductivity = (float(mean_state[k]) for k in ("viscosity", "conductivity"))
    else:
        viscosity, conductivity = _transport_coefficients(case, density, expansion, heat_capacity, delta_t)
        transport = ConstantTransport(viscosity, conductivity)
    free_fall = math.sqrt(gravity * expansion * delta_t * height)
    if f.eos in ("linear", "helium"):  # isobaric EOS: an artificial sound speed
        if n.sound_speed is not None:
            sound_speed = n.sound_speed
        elif free_fall > 0:
            sound_speed = sound_speed_factor(n.sound_speed_factor, expansion * delta_t) * free_fall
        else:
            raise FluidError("numerics.sound_speed", "t_hot = t_cold or g = 0 gives no free-fall velocity: give numerics.sound_speed")
        eos = eos_factory(sound_speed)
    else:
        eos = eos_factory(None)
        sound_speed = float(eos.evaluate(np.array([density]), np.array([isobaric_state(eos, reference_pressure, t_mean)[1]]))["sound_speed"][0])
    if n.background_pressure is not None:
        background = n.background_pressure
    else:
        # The force sees P = p - p_hydrostatic(z) + p_bg (rbcsph.physics.passes.Physics). A
        # particle lattice resists shear with a modulus ~ P, so any p_bg makes the
        # fluid elastic: at p_bg = 0.25 rho U_ff^2 (and even 0.05) the Ra = 2000 roll
        # mode oscillates instead of growing; at 0 it grows at the linear-theory rate
        # (docs/method.md §4, docs/validation.md). Hence no background pressure.
        factor = 0.0 if n.background_pressure_factor is None else n.background_pressure_factor
        velocity_scale = free_fall if free_fall > 0 else sound_speed / 20.0
        background = factor * density * velocity_scale**2
    return FluidModel(
        eos=eos,
        transport=transport,
        reference_pressure=reference_pressure,
        mean_temperature=t_mean,
        temperature_difference=delta_t,
        density=density,
        expansion=expansion,
        heat_capacity_p=heat_capacity,
        viscosity=viscosity,
        conductivity=conductivity,
        gravity=gravity,
        height=height,
        sound_speed=sound_speed,
        background_pressure=background,
        property_contrasts=_property_contrasts(case, eos, transport, reference_pressure, tables),
    )


def sound_speed_factor(given, buoyancy: float) -> float:
    """c / U_ff: given, or the smallest meeting physics.md §4 (a)-(c):
    Mach <= 0.05 at |v| ~ 0.3 U_ff needs 20 (also makes Mach^2 / (alpha dT) small),
    hydrostatic compression g L / c^2 <= 0.05 needs sqrt(20 / (alpha dT))."""
    if given is not None:
        return given
    return max(20.0, math.sqrt(20.0 / buoyancy)) if buoyancy > 0 else 20.0


def _transport_coefficients(case, density, expansion, heat_capacity, delta_t):
    """mu and lambda: given, or from Ra and Pr (nu = sqrt(Pr g alpha dT L^3 / Ra), kappa = nu / Pr)."""
    f = case.fluid
    if f.viscosity is not None:
        return f.viscosity, f.conductivity
    buoyancy = f.gravity * expansion * delta_t * case.cell.height**3
    if buoyancy <= 0:
        raise FluidError("fluid.rayleigh", "Ra needs t_hot > t_cold and g > 0; give fluid.viscosity and fluid.conductivity instead")
    nu = math.sqrt(f.prandtl * buoyancy / f.rayleigh)
    kappa = nu / f.prandtl
    return density * nu, density * heat_capacity * kappa


def helium_tables(case):
    """CoolProp tables of the case's isobar over [t_cold - margin, t_hot + margin]
    (margin = fluid.helium.temperature_margin); FluidError naming the key otherwise."""
    from rbcsph.fluids.helium import FLUID, TableRangeError, check_isobar, isobar_tables

    f, t_cold, t_hot = case.fluid, case.plates.t_cold, case.plates.t_hot
    margin = f.helium.temperature_margin
    if not margin > 0:  # the plates must lie inside the table, and particle T overshoots them a little
        raise FluidError("fluid.helium.temperature_margin", f"must be > 0 K for the CoolProp tables (got {margin:g})")
    keys = {"low": "plates.t_cold", "high": "plates.t_hot", "pressure": "fluid.pressure"}
    try:  # the plates themselves first: their key is the one to fix
        check_isobar(FLUID, f.pressure, t_cold, t_hot)
    except TableRangeError as error:
        raise FluidError(keys.get(error.side, "fluid.eos"), str(error)) from None
    low, high = t_cold - margin, t_hot + margin
    try:
        return isobar_tables(f.pressure, (low, high), fluid=FLUID)
    except TableRangeError as error:
        if error.side in ("low", "high"):  # only the margin reaches past the limit
            room = t_cold - error.limit if error.side == "low" else error.limit - t_hot
            raise FluidError("fluid.helium.temperature_margin",
                             f"{margin:g} K reaches past the limit, must be below {room:.6g} K here: {error}") from None
        raise FluidError(keys.get(error.side, "fluid.helium.temperature_margin"), str(error)) from None


def _fit_from_file(path):
    """PolynomialFit from a coefficient file of `rbcsph fit-eos --save` (errors name file and key)."""
    from rbcsph.fluids.fit_eos import FitFileError, load_fit_file

    key = "fluid.quadratic_fit.coefficients_file"
    try:
        spec = load_fit_file(path)
    except FitFileError as error:
        raise FluidError(key, str(error)) from None
    from rbcsph.fluids.eos import PolynomialFit

    try:
        return PolynomialFit(spec["coefficients"], order=spec["order"], reference_density=spec["reference_density"],
                             reference_entropy=spec["reference_entropy"],
                             temperature_range=spec["temperature_range"], density_range=spec["density_range"])
    except ValueError as error:
        raise FluidError(key, f"{path}: {error}") from None


def _property_contrasts(case, eos, transport, pressure, tables) -> dict:
    """rho, mu, lambda, c_p, alpha at T_hot and T_cold on the isobar, and their ratio hot/cold.

    rho, alpha, c_p from the CoolProp tables for helium (which add the physical sound
    speed), else from the EOS (rho by inversion, alpha and c_p by differences: None where
    those leave the EOS's range); mu, lambda from the transport model the run uses.
    """
    t_hot, t_cold = case.plates.t_hot, case.plates.t_cold
    if tables is not None:
        values = tables.evaluate(np.array([t_hot, t_cold]))
        values["physical_sound_speed"] = values.pop("sound_speed")
        values = {k: values[k] for k in (*CONTRAST_KEYS, "physical_sound_speed")}
    else:
        values = {k: [None, None] for k in CONTRAST_KEYS}
        for side, temperature in enumerate((t_hot, t_cold)):
            try:
                values["density"][side] = isobaric_state(eos, pressure, temperature)[0]
                _, values["expansion"][side], values["heat_capacity_p"][side] = isobaric_coefficients(
                    eos, pressure, temperature)
            except ValueError:  # a difference step outside the EOS's range
                pass
    # mu, lambda as the run uses them (constants where the case overrides the tables)
    values["viscosity"], values["conductivity"] = transport.evaluate(np.array([t_hot, t_cold]))
    contrasts = {}
    for k, (hot, cold) in values.items():
        hot, cold = (None if v is None else float(v) for v in (hot, cold))
        ratio = hot / cold if hot is not None and cold else None
        contrasts[k] = {"hot": hot, "cold": cold, "ratio": ratio}
    return contrasts
