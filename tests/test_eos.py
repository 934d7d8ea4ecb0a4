"""Equations of state (docs/physics.md §4): thermodynamic identities, inverses, tables.

Derivatives are 4th-order central differences with steps 1e-3 of the variable's scale:
truncation ~1e-12 and round-off ~1e-13, times the cancellation factor of liquids
(B/p ~ 1e4 for the stiffened water), so rtol = 1e-6 is tight.
"""

from dataclasses import dataclass

import numpy as np
import pytest

from rbcsph.fluids.eos import (EOS_REGISTRY, IsobaricEOS, LinearLaw, PolynomialFit, QuadraticFit,
                        StiffenedGas, TableLaw, make_eos)
from rbcsph.fluids.eos.polynomial import THESIS_HELIUM

HELIUM_GAS_CONSTANT = 2077.1  # J/(kg K)
HELIUM_CP = 5193.0  # J/(kg K), ideal monatomic gas
CP_RISE = 4.0  # K^2: synthetic c_p = HELIUM_CP (1 + CP_RISE/T^2), rising towards saturation
P0 = 1e5  # Pa
STEP = 1e-3  # relative finite-difference step
FD_WEIGHTS = np.array([1.0, -8.0, 8.0, -1.0]) / 12.0  # offsets -2, -1, 1, 2
OFFSETS = np.array([-2.0, -1.0, 1.0, 2.0])


def helium_isobar(n):
    """Synthetic helium isobar at P0, uniform in T (non-uniform in s): ideal-gas rho."""
    temperature = np.linspace(4.0, 6.0, n)
    cp = HELIUM_CP * (1.0 + CP_RISE / temperature**2)
    return temperature, P0 / (HELIUM_GAS_CONSTANT * temperature), cp


def helium_entropy(temperature):
    """s = int_4K^T c_p/T dT (s = 0 at 4 K)."""
    return HELIUM_CP * (np.log(temperature / 4.0) - 0.5 * CP_RISE * (temperature**-2 - 1.0 / 16.0))


def helium_exact(s):
    """The generating isobar at entropy s: T (Newton on s(T)), rho, h = int c_p dT."""
    temperature = 4.0 * np.exp(s / HELIUM_CP)
    for _ in range(30):
        cp = HELIUM_CP * (1.0 + CP_RISE / temperature**2)
        temperature = temperature - (helium_entropy(temperature) - s) * temperature / cp
    enthalpy = HELIUM_CP * ((temperature - 4.0) - CP_RISE * (1.0 / temperature - 0.25))
    return temperature, P0 / (HELIUM_GAS_CONSTANT * temperature), enthalpy


@dataclass
class Case:
    eos: object
    density: np.ndarray  # sample states, broadcast together
    entropy: np.ndarray


def _off_isobar(law, entropy, compressions):
    rho_th = law.evaluate(entropy)["density"]
    return rho_th[:, None] * (1.0 + np.asarray(compressions))[None, :], entropy[:, None]


def _build(name):
    if name == "air":
        return Case(StiffenedGas(1.2, 1e5, 343.0, 1.4, 718.0), np.array([[0.9, 1.2, 1.6]]),
                    np.array([[-200.0], [0.0], [300.0]]))
    if name == "water":  # Le Metayer et al. (2004) liquid: gamma 2.35, p_inf 1e9 Pa
        return Case(StiffenedGas(1000.0, 1e5, 1533.0, 2.35, 1816.0),
                    np.array([[1000.0, 1000.1, 1000.3]]), np.array([[0.0], [0.1], [0.3]]))
    if name in ("thesis_helium", "cubic_fit"):
        eos = QuadraticFit.thesis_helium()
        if name == "cubic_fit":  # order 3: Newton inverses instead of closed forms
            coefficients = {**eos.coefficients, (3, 0): 0.05, (2, 1): 1e-4, (0, 3): 1e-9}
            eos = PolynomialFit(coefficients, order=3, reference_density=eos.reference_density,
                                reference_entropy=eos.reference_entropy)
        s = eos.reference_entropy + np.array([[-50.0], [0.0], [50.0]])
        return Case(eos, np.array([[11.4, 11.78, 12.2]]), s)
    if name == "isobaric_linear":
        law = LinearLaw(density=1.0, expansion=1e-3, heat_capacity=1000.0,
                        reference_temperature=300.0)
        rho, s = _off_isobar(law, np.array([-50.0, 0.0, 80.0]), [-0.02, 0.0, 0.03])
        # c large enough that the off-isobar terms in T and dT/ds exceed the tolerance
        return Case(IsobaricEOS(law, pressure=P0, sound_speed=100.0), rho, s)
    if name == "isobaric_table":
        law = TableLaw.from_isobar(*helium_isobar(41))
        ds = law.entropy[1] - law.entropy[0]
        s = law.entropy[0] + (np.array([5, 17, 31]) + 0.37) * ds  # off-node, stencils in-cell
        rho, s = _off_isobar(law, s, [-0.005, 0.0, 0.015])  # x - ln(1+x): series, direct
        return Case(IsobaricEOS(law, pressure=P0, sound_speed=100.0), rho, s)
    raise KeyError(name)


CASES = ["air", "water", "thesis_helium", "cubic_fit", "isobaric_linear", "isobaric_table"]
_built = {}


def _case(name):
    """Cached: each EOS object compiles its kernel once for the session."""
    if name not in _built:
        _built[name] = _build(name)
    return _built[name]


@pytest.fixture(params=CASES)
def case(request):
    return _case(request.param)


def _derivative(eos, key, rho, s, wrt):
    """4th-order central difference of eos.evaluate(...)[key] (key "energy" etc.)."""
    rho, s = np.broadcast_arrays(rho, s)
    if wrt == "density":
        h = STEP * rho
        values = eos.evaluate(rho[..., None] + OFFSETS * h[..., None], s[..., None])[key]
    else:
        h = np.full_like(s, STEP * eos.entropy_scale)
        values = eos.evaluate(rho[..., None], s[..., None] + OFFSETS * h[..., None])[key]
    return values @ FD_WEIGHTS / h


def test_pressure_is_rho_squared_de_drho(case):
    state = case.eos.evaluate(case.density, case.entropy)
    de_drho = _derivative(case.eos, "energy", case.density, case.entropy, "density")
    np.testing.assert_allclose(case.density**2 * de_drho, state["pressure"], rtol=1e-6)


def test_temperature_is_de_ds(case):
    state = case.eos.evaluate(case.density, case.entropy)
    de_ds = _derivative(case.eos, "energy", case.density, case.entropy, "entropy")
    np.testing.assert_allclose(de_ds, state["temperature"], rtol=1e-6)


def test_sound_speed_is_dp_drho(case):
    state = case.eos.evaluate(case.density, case.entropy)
    dp_drho = _derivative(case.eos, "pressure", case.density, case.entropy, "density")
    np.testing.assert_allclose(np.sqrt(dp_drho), state["sound_speed"], rtol=1e-6)


def test_heat_capacity_is_t_over_dt_ds(case):
    state = case.eos.evaluate(case.density, case.entropy)
    dT_ds = _derivative(case.eos, "temperature", case.density, case.entropy, "entropy")
    np.testing.assert_allclose(state["temperature"] / dT_ds, state["heat_capacity_v"], rtol=1e-6)


def test_entropy_inverts_temperature(case):
    rho, s = np.broadcast_arrays(case.density, case.entropy)
    temperature = case.eos.evaluate(rho, s)["temperature"]
    recovered = case.eos.entropy(rho, temperature)
    assert recovered.shape == s.shape and recovered.dtype == np.float64
    scale = np.abs(s).max() + case.eos.entropy_scale  # s may be 0
    np.testing.assert_allclose(recovered, s, rtol=0, atol=1e-10 * scale)


def test_density_inverts_pressure(case):
    rho, s = np.broadcast_arrays(case.density, case.entropy)
    pressure = case.eos.evaluate(rho, s)["pressure"]
    np.testing.assert_allclose(case.eos.density(pressure, s), rho, rtol=1e-10)


@pytest.mark.parametrize("name", ["air", "water"])
def test_stiffened_gas_reference_state(name):
    eos = _case(name).eos
    state = eos.evaluate(eos.reference_density, 0.0)
    gamma = eos.gamma
    t0 = eos.reference_sound_speed**2 / (eos.isochoric_heat_capacity * gamma * (gamma - 1.0))
    np.testing.assert_allclose(state["pressure"], eos.reference_pressure, rtol=1e-10)
    np.testing.assert_allclose(state["temperature"], t0, rtol=1e-14)
    np.testing.assert_allclose(state["sound_speed"], eos.reference_sound_speed, rtol=1e-14)
    assert state["pressure"].shape == ()


def test_stiffened_air_is_nearly_ideal_at_293_kelvin():
    eos = _case("air").eos
    assert eos.reference_temperature == pytest.approx(292.6, abs=0.05)  # c0^2/(cV gamma (gamma-1))


@pytest.mark.parametrize("name", ["isobaric_linear", "isobaric_table"])
def test_isobaric_eos_is_the_real_fluid_on_the_isobar(name):
    eos = _case(name).eos
    s = np.linspace(*np.clip(eos.entropy_range, -100.0, 2000.0), 7)[1:-1]
    law = eos.law.evaluate(s)
    state = eos.evaluate(law["density"], s)
    np.testing.assert_allclose(state["pressure"], P0, rtol=1e-14)
    np.testing.assert_allclose(state["temperature"], law["temperature"], rtol=1e-14)
    np.testing.assert_allclose(state["sound_speed"], eos.artificial_sound_speed, rtol=1e-14)


def test_linear_law_is_boussinesq():
    law = LinearLaw(density=1.0, expansion=1e-3, heat_capacity=1000.0, reference_temperature=300.0)
    temperature = np.array([290.0, 300.0, 330.0])
    s = law.entropy_of_temperature(temperature)
    np.testing.assert_allclose(s, 1000.0 * np.log(temperature / 300.0), rtol=1e-14)
    boussinesq = 1.0 - 1e-3 * (temperature - 300.0)
    np.testing.assert_allclose(law.evaluate(s)["density"], boussinesq, rtol=1e-14)


def test_thesis_preset_reference_state():
    eos = QuadraticFit.thesis_helium()
    assert eos.thesis_coefficients == THESIS_HELIUM
    state = eos.evaluate(11.78, eos.reference_entropy)
    assert eos.reference_entropy == pytest.approx(9672.27, abs=0.01)  # T = 5 K at 11.78 kg/m^3
    assert state["temperature"] == pytest.approx(5.0, rel=1e-12)
    assert state["pressure"] == pytest.approx(93765.7, rel=1e-6) == eos.reference_pressure
    assert state["sound_speed"] == pytest.approx(112.114, rel=1e-5)  # CoolProp: 119.6 m/s
    assert state["heat_capacity_v"] == pytest.approx(5.0 / (2.0 * 7.7031e-4), rel=1e-12)
    near = eos.evaluate(11.78, 9.8e3)  # the brief's s ~ 9.8e3: T ~ 5.2 K, p ~ 1e5 Pa
    assert near["temperature"] == pytest.approx(5.1968, abs=1e-4)
    assert near["pressure"] == pytest.approx(1.00441e5, rel=1e-5)


def test_fit_rejects_states_outside_its_box():
    eos = _case("thesis_helium").eos
    with pytest.raises(ValueError, match=r"temperature .* outside the valid range"):
        eos.evaluate(11.78, eos.reference_entropy + 500.0)  # T = 5.77 K
    with pytest.raises(ValueError, match=r"density .* outside the valid range"):
        eos.entropy(14.0, 5.0)


def _law_errors(n, s):
    law = TableLaw.from_isobar(*helium_isobar(n))
    values = law.evaluate(s)
    exact = helium_exact(s)
    keys = ("temperature", "density", "enthalpy")
    return np.array([np.abs(values[k] - e).max() / np.abs(e).max() for k, e in zip(keys, exact)])


def test_table_law_converges_at_fourth_order():
    """Full set-up path: s by quadrature, resampling, uniform Hermite table.

    h mixes the Hermite-integral error with the s-quadrature error (opposite signs), so
    its ratio is irregular per halving; it is checked over two halvings (16^2 = 256).
    """
    s = np.random.default_rng(0).uniform(0.0, helium_entropy(6.0), 400)
    errors = np.array([_law_errors(n, s) for n in (11, 21, 41)])  # halving the spacing
    assert np.all(errors[-1] < [3e-10, 2e-9, 1e-10]), errors  # T, rho, h relative to max
    temperature_and_density = errors[:-1, :2] / errors[1:, :2]
    assert np.all(temperature_and_density > 8.0), temperature_and_density
    assert errors[0, 2] / errors[2, 2] > 64.0, errors[:, 2]


@pytest.mark.parametrize("name", ["isobaric_linear", "isobaric_table"])
def test_law_derivatives_are_exact(name):
    """dh/ds = T, and T', rho', rho'' are the derivatives of the interpolants."""
    law = _case(name).eos.law
    if name == "isobaric_table":  # mid-cell points; stencils stay within a cell
        s = law.entropy[0] + (np.array([3, 20, 36]) + 0.5) * (law.entropy[1] - law.entropy[0])
    else:
        s = np.array([-30.0, 0.0, 70.0])
    h = STEP * law.entropy_scale
    shifted = law.evaluate(s[:, None] + OFFSETS * h)
    values = law.evaluate(s)
    for integral, derivative in (("enthalpy", "temperature"), ("temperature", "temperature_ds"),
                                 ("density", "density_ds"), ("density_ds", "density_ds2")):
        finite_difference = shifted[integral] @ FD_WEIGHTS / h
        np.testing.assert_allclose(finite_difference, values[derivative], rtol=1e-8)


def test_table_law_range():
    law = _case("isobaric_table").eos.law
    s_min, s_max = law.entropy_range
    assert law.temperature_range == (4.0, 6.0)
    with pytest.raises(ValueError, match=r"entropy .* outside the valid range \[0, "):
        law.evaluate(s_max + 1.0)
    with pytest.raises(ValueError, match=r"temperature .* outside the valid range \[4, 6\]"):
        law.entropy_of_temperature(3.5)
    inside = law.entropy_of_temperature(np.array([4.0, 4.5, 6.0]))
    np.testing.assert_allclose(law.evaluate(inside)["temperature"], [4.0, 4.5, 6.0], rtol=1e-13)
    clamped = law._run(False, np.array([s_max, s_max + 50.0, s_min - 50.0]))  # Taichi scope clamps
    np.testing.assert_array_equal(clamped["temperature"], [6.0, 6.0, 4.0])


def test_isobaric_table_rejects_out_of_range_states():
    eos = _case("isobaric_table").eos
    with pytest.raises(ValueError, match="entropy"):
        eos.evaluate(9.0, eos.entropy_range[1] + 10.0)
    with pytest.raises(ValueError, match="outside"):
        eos.entropy(10.0, 7.0)


def test_make_eos_registry():
    names = ["isobaric_linear", "isobaric_table", "quadratic_fit", "stiffened_gas"]
    assert sorted(EOS_REGISTRY) == names
    assert isinstance(make_eos({"name": "quadratic_fit"}), QuadraticFit)
    air = {"name": "stiffened_gas", "density": 1.2, "pressure": 1e5, "sound_speed": 343.0,
           "gamma": 1.4, "heat_capacity_v": 718.0}
    gas = make_eos(air)
    assert isinstance(gas, StiffenedGas) and gas.name == "stiffened_gas"
    assert gas.reference_temperature == _case("air").eos.reference_temperature
    linear = make_eos({"name": "isobaric_linear", "pressure": P0, "sound_speed": 10.0,
                       "density": 1.0, "expansion": 1e-3, "heat_capacity": 1000.0,
                       "reference_temperature": 300.0})
    assert isinstance(linear.law, LinearLaw) and linear.name == "isobaric_linear"
    state = linear.evaluate(1.0, 0.0)
    assert state["pressure"] == P0 and state["temperature"] == 300.0
    temperature, density, cp = helium_isobar(11)
    table = make_eos({"name": "isobaric_table", "pressure": P0, "sound_speed": 2.0,
                      "temperature": temperature, "density": density, "heat_capacity_p": cp})
    assert isinstance(table.law, TableLaw) and table.reference_pressure == P0
    assert table.name == "isobaric_table" and table.temperature_range == (4.0, 6.0)
    with pytest.raises(ValueError, match="valid names"):
        make_eos({"name": "tait"})
    with pytest.raises(ValueError, match="stiffened_gas"):
        make_eos({"name": "stiffened_gas", "density": 1.2})  # missing parameters
    with pytest.raises(ValueError, match="colour"):
        make_eos({**air, "colour": "blue"})  # unknown key
    assert "QuadraticFit(" in repr(make_eos({"name": "quadratic_fit"}))
