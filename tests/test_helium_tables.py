"""CoolProp helium tables (rbcsph.fluids.helium) and the helium fluid (docs/physics.md §4.3).

References are direct CoolProp calls (PropsSI), independent of the AbstractState path
the tables are built with. Off-node temperatures: mid-cell points of the temperature
grid and seeded uniform ones, none closer than 1 % of a cell to a node.
"""

import logging
import math
import os

import numpy as np
import pytest
from CoolProp.CoolProp import PropsSI

from rbcsph.fluids import helium
from rbcsph.config.case import case_from_dict
from rbcsph.fluids.eos import IsobaricEOS, TableLaw
from rbcsph.build.fluid import build_fluid
from rbcsph.fluids.model import FluidError, sound_speed_factor
from rbcsph.fluids.transport import ConstantTransport, TabulatedTransport

P0 = 1e5  # Pa
T_RANGE = (4.5, 6.0)  # K, gas: T_sat(1e5 Pa) = 4.21 K
OTHER = (2e5, (5.1, 6.5))  # gas just above T_sat(2e5 Pa) = 5.02 K, T_c = 5.195 K inside
COOLPROP_KEYS = {"density": "D", "heat_capacity_p": "C", "entropy": "S", "enthalpy": "H", "viscosity": "V",
                 "conductivity": "L", "expansion": "ISOBARIC_EXPANSION_COEFFICIENT", "sound_speed": "A"}
SOLVER_KEYS = ("density", "heat_capacity_p", "entropy", "enthalpy", "viscosity", "conductivity")
AGREEMENT = 1e-6  # relative, the promise of rbcsph.fluids.helium


@pytest.fixture(scope="module", autouse=True)
def cache_directory(tmp_path_factory):
    """Tables of this module go to a fresh cache, not the user's."""
    old = os.environ.get("RBCSPH_CACHE")
    os.environ["RBCSPH_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    yield
    if old is None:
        os.environ.pop("RBCSPH_CACHE")
    else:
        os.environ["RBCSPH_CACHE"] = old


_tables = {}


def tables_at(pressure, t_range):
    if (pressure, t_range) not in _tables:
        _tables[pressure, t_range] = helium.isobar_tables(pressure, t_range)
    return _tables[pressure, t_range]


def coolprop(key, temperature, pressure):
    return np.array([PropsSI(COOLPROP_KEYS.get(key, key), "T", t, "P", pressure, "Helium") for t in temperature])


def off_node_temperatures(tables, n=50):
    t = tables.temperature
    middles = 0.5 * (t[:-1] + t[1:])
    picked = middles[np.linspace(0, len(middles) - 1, n // 2).astype(int)]
    uniform = np.random.default_rng(7).uniform(t[0], t[-1], n - len(picked))
    temperature = np.sort(np.concatenate([picked, uniform]))
    spacing = t[1] - t[0]
    assert np.min(np.abs(temperature[:, None] - t[None, :])) > 0.01 * spacing
    return temperature


def solver_properties(tables, temperature):
    """What the solver's objects give at T: the Taichi TableLaw and TabulatedTransport."""
    law = tables.law()
    s = law.entropy_of_temperature(temperature)
    values = law.evaluate(s)
    np.testing.assert_allclose(values["temperature"], temperature, rtol=1e-13)
    mu, conductivity = tables.transport().evaluate(temperature)
    return {"density": values["density"], "heat_capacity_p": values["temperature"] / values["temperature_ds"],
            "entropy": s, "enthalpy": values["enthalpy"], "viscosity": mu, "conductivity": conductivity}


@pytest.mark.parametrize("pressure, t_range", [(P0, T_RANGE), OTHER])
def test_solver_tables_match_coolprop_off_node(pressure, t_range):
    tables = tables_at(pressure, t_range)
    temperature = off_node_temperatures(tables)
    table = solver_properties(tables, temperature)
    errors = {k: np.max(np.abs(table[k] / coolprop(k, temperature, pressure) - 1.0)) for k in SOLVER_KEYS}
    print(f"\n{tables!r}: solver tables vs PropsSI, max relative error:",
          ", ".join(f"{k} {v:.2e}" for k, v in errors.items()))
    assert all(v < AGREEMENT for v in errors.values()), errors


def test_diagnostic_tables_match_coolprop_off_node():
    tables = tables_at(P0, T_RANGE)
    temperature = off_node_temperatures(tables)
    table = tables.evaluate(temperature)
    errors = {k: np.max(np.abs(table[k] / coolprop(k, temperature, P0) - 1.0)) for k in COOLPROP_KEYS}
    print("\nT-grid tables vs PropsSI:", ", ".join(f"{k} {v:.2e}" for k, v in errors.items()))
    assert all(v < AGREEMENT for v in errors.values()), errors
    # the diagnostic mu, lambda are the solver's cubic (same nodes and limited slopes)
    mu, conductivity = tables.transport().evaluate(temperature)
    np.testing.assert_allclose(table["viscosity"], mu, rtol=1e-13)
    np.testing.assert_allclose(table["conductivity"], conductivity, rtol=1e-13)


def test_build_time_check_measures_what_it_promises():
    tables = tables_at(P0, T_RANGE)
    assert set(tables.errors) == {"temperature", "density", "heat_capacity_p", "enthalpy", "entropy",
                                  *(f"grid_{k}" for k in helium.PROPERTIES)}
    assert max(tables.errors.values()) <= helium.ERROR_TARGET
    assert tables.temperature_range == T_RANGE and tables.law().temperature_range == T_RANGE
    # the law's nodes: uniform in s, CoolProp's own s and h at the ends
    s_ends = [PropsSI("S", "T", t, "P", P0, "Helium") for t in T_RANGE]
    # (PropsSI's PT flash alone converges to ~1e-12; the tables polish the density)
    np.testing.assert_allclose(tables.law().entropy_range, s_ends, rtol=1e-10)
    h_cold = tables.law().evaluate(np.array([tables.law().entropy_range[0]]))["enthalpy"]
    np.testing.assert_allclose(h_cold, PropsSI("H", "T", T_RANGE[0], "P", P0, "Helium"), rtol=1e-10)


def test_out_of_range_is_an_error_naming_the_range():
    tables = tables_at(P0, T_RANGE)
    with pytest.raises(helium.TableRangeError, match=r"6\.1 K outside the table range \[4\.5, 6\] K"):
        tables.evaluate([5.0, 6.1])
    with pytest.raises(ValueError, match=r"temperature .* outside the valid range \[4\.5, 6\]"):
        tables.transport().evaluate(4.4)
    with pytest.raises(ValueError, match=r"temperature .* outside the valid range \[4\.5, 6\]"):
        tables.law().entropy_of_temperature(6.2)
    with pytest.raises(helium.TableRangeError, match=r"outside CoolProp's range \[2\.1768"):
        helium.check_isobar("Helium", P0, 1.5, 3.0)  # below the lambda point
    with pytest.raises(helium.TableRangeError, match="pressure outside"):
        helium.check_isobar("Helium", -1.0, 4.5, 5.0)
    with pytest.raises(helium.TableRangeError, match="does not know the fluid 'Helum'"):
        helium.check_isobar("Helum", P0, 4.5, 5.0)
    with pytest.raises(helium.TableRangeError, match="t_min < t_max"):
        helium.build_tables(P0, (5.0, 5.0))


@pytest.mark.parametrize("pressure", [P0, 2.2e5])  # 2.2e5 Pa: just below p_c = 2.283e5 Pa
def test_tables_refuse_to_cross_saturation(pressure):
    t_sat = PropsSI("T", "P", pressure, "Q", 1, "Helium")
    with pytest.raises(helium.TableRangeError, match="crosses the saturation line") as info:
        helium.isobar_tables(pressure, (t_sat - 0.2, t_sat + 1.0))
    assert f"T_sat = {t_sat:.6g} K" in str(info.value)
    assert info.value.side == "low" and info.value.limit == pytest.approx(t_sat, rel=1e-12)
    assert helium.saturation_temperature("Helium", 3e5) is None  # supercritical: no line


def test_cache_hit_is_identical_and_damage_is_rebuilt(tmp_path, monkeypatch, caplog):
    t_range = (4.6, 4.9)
    first = helium.isobar_tables(P0, t_range, directory=tmp_path)
    (path,) = tmp_path.iterdir()  # one file, no temporary left behind
    assert path.suffix == ".npz" and path.name.startswith("helium_isobar_")

    def no_build(*args, **kwargs):
        raise AssertionError("CoolProp called although the cache holds the table")

    monkeypatch.setattr(helium, "build_tables", no_build)
    hit = helium.isobar_tables(P0, t_range, directory=tmp_path)
    for key, array in first.arrays().items():
        assert np.array_equal(hit.arrays()[key], array), key
    assert hit.errors == first.errors and hit.n_nodes == first.n_nodes
    monkeypatch.undo()
    good = path.read_bytes()
    for damage in (b"not a zip file", good[: len(good) // 2]):
        path.write_bytes(damage)
        with caplog.at_level(logging.WARNING, logger="rbcsph.fluids.helium"):
            rebuilt = helium.isobar_tables(P0, t_range, directory=tmp_path)
        assert "rebuilding the damaged property cache" in caplog.text
        caplog.clear()
        for key, array in first.arrays().items():
            assert np.array_equal(rebuilt.arrays()[key], array), key
        helium._load(path, helium._cache_key("Helium", P0, *t_range, None, helium.ERROR_TARGET))  # sound again
    other = helium.isobar_tables(P0, t_range, n_nodes=31, directory=tmp_path)  # another key, another file
    assert other.n_nodes >= 31 and len(list(tmp_path.iterdir())) == 2


# --- the helium isobaric EOS: thermodynamic identities (as tests/test_eos.py) -----------------
FD = np.array([1.0, -8.0, 8.0, -1.0]) / 12.0  # 4th-order central difference, offsets -2, -1, 1, 2
OFFSETS = np.array([-2.0, -1.0, 1.0, 2.0])


@pytest.fixture(scope="module")
def helium_eos():
    """IsobaricEOS on the CoolProp law, an artificial c as in a run; states in-cell, off the isobar."""
    law = tables_at(P0, T_RANGE).law()
    eos = IsobaricEOS(law, pressure=P0, sound_speed=30.0)
    ds = law.entropy[1] - law.entropy[0]
    s = law.entropy[0] + (np.array([7, 60, 133]) + 0.37) * ds
    rho = law.evaluate(s)["density"][:, None] * (1.0 + np.array([-0.005, 0.0, 0.015]))[None, :]
    return eos, rho, np.broadcast_to(s[:, None], rho.shape), 1e-2 * ds  # steps stay inside the cell


def _derivative(eos, key, rho, s, step_s, wrt):
    if wrt == "density":
        h = 1e-4 * rho
        values = eos.evaluate(rho[..., None] + OFFSETS * h[..., None], s[..., None])[key]
    else:
        h = np.full_like(s, step_s)
        values = eos.evaluate(rho[..., None], s[..., None] + OFFSETS * h[..., None])[key]
    return values @ FD / h


def test_helium_eos_identities(helium_eos):
    eos, rho, s, step = helium_eos
    state = eos.evaluate(rho, s)
    np.testing.assert_allclose(rho**2 * _derivative(eos, "energy", rho, s, step, "density"), state["pressure"],
                               rtol=1e-6)
    np.testing.assert_allclose(_derivative(eos, "energy", rho, s, step, "entropy"), state["temperature"], rtol=1e-6)
    np.testing.assert_allclose(np.sqrt(_derivative(eos, "pressure", rho, s, step, "density")),
                               state["sound_speed"], rtol=1e-6)
    dT_ds = _derivative(eos, "temperature", rho, s, step, "entropy")
    np.testing.assert_allclose(state["temperature"] / dT_ds, state["heat_capacity_v"], rtol=1e-6)


def test_helium_eos_is_coolprop_on_the_isobar(helium_eos):
    eos, rho, s, _ = helium_eos
    on = eos.law.evaluate(s[:, 1])
    state = eos.evaluate(on["density"], s[:, 1])
    np.testing.assert_allclose(state["pressure"], P0, rtol=1e-14)
    temperature = state["temperature"]
    np.testing.assert_allclose(on["density"], coolprop("density", temperature, P0), rtol=AGREEMENT)
    np.testing.assert_allclose(s[:, 1], coolprop("entropy", temperature, P0), rtol=AGREEMENT)
    # inverses, as the set-up uses them
    np.testing.assert_allclose(eos.entropy(rho, eos.evaluate(rho, s)["temperature"]), s, rtol=1e-10)
    np.testing.assert_allclose(eos.density(eos.evaluate(rho, s)["pressure"], s), rho, rtol=1e-12)


# --- build_fluid of a helium case ----------------------------------------------------------------
HELIUM_CASE = {"dim": 2, "cell": {"height": 0.01, "aspect_ratio": 2.0, "sides": "periodic"},
               "resolution": {"particles_per_height": 16}, "plates": {"t_hot": 5.05, "t_cold": 5.0},
               "fluid": {"eos": "helium"}, "run": {"t_end": 1.0, "seed": 1}}


def helium_case(**fluid):
    data = {**HELIUM_CASE, "fluid": {"eos": "helium", **fluid}}
    return case_from_dict(data)


def test_helium_fluid_numbers_are_coolprops():
    model = build_fluid(helium_case())
    t_mean, delta_t, height, g = 5.025, 0.05, 0.01, 9.81
    rho, alpha, cp, mu, conductivity = (coolprop(k, [t_mean], P0)[0] for k in
                                        ("density", "expansion", "heat_capacity_p", "viscosity", "conductivity"))
    nu, kappa = mu / rho, conductivity / (rho * cp)
    assert model.rayleigh == pytest.approx(g * alpha * delta_t * height**3 / (nu * kappa), rel=1e-6)
    assert model.prandtl == pytest.approx(nu / kappa, rel=1e-6)
    for value, exact in ((model.density, rho), (model.expansion, alpha), (model.heat_capacity_p, cp),
                         (model.viscosity, mu), (model.conductivity, conductivity)):
        assert value == pytest.approx(exact, rel=1e-6)
    # the isobaric EOS on the CoolProp law over the plates +- margin, with the linear law's c
    assert isinstance(model.eos, IsobaricEOS) and isinstance(model.eos.law, TableLaw)
    assert model.eos.law.temperature_range == pytest.approx((4.5, 5.55), abs=1e-12)
    assert model.eos.reference_pressure == P0
    free_fall = math.sqrt(g * alpha * delta_t * height)
    c = sound_speed_factor(None, alpha * delta_t) * free_fall
    assert model.sound_speed == pytest.approx(c, rel=1e-6) == model.eos.artificial_sound_speed
    assert isinstance(model.transport, TabulatedTransport)
    assert model.transport.temperature_range == model.eos.law.temperature_range
    # property contrasts between the plates, into the summary
    contrasts = model.summary()["property_contrasts"]
    for key in ("density", "viscosity", "conductivity", "heat_capacity_p", "expansion"):
        hot, cold = coolprop(key, [5.05, 5.0], P0)
        assert contrasts[key]["hot"] == pytest.approx(hot, rel=1e-6)
        assert contrasts[key]["cold"] == pytest.approx(cold, rel=1e-6)
        assert contrasts[key]["ratio"] == pytest.approx(hot / cold, rel=2e-6)
    assert contrasts["physical_sound_speed"]["cold"] == pytest.approx(coolprop("A", [5.0], P0)[0], rel=1e-6)


def test_helium_fluid_constant_transport_override():
    model = build_fluid(helium_case(viscosity=2e-6, conductivity=0.02))
    assert isinstance(model.transport, ConstantTransport)
    assert (model.viscosity, model.conductivity) == (2e-6, 0.02)
    assert model.property_contrasts["viscosity"]["ratio"] == 1.0


def test_helium_fluid_errors_name_the_key():
    t_sat = PropsSI("T", "P", P0, "Q", 1, "Helium")
    with pytest.raises(FluidError, match="saturation line") as info:
        build_fluid(case_from_dict({**HELIUM_CASE, "plates": {"t_hot": 4.5, "t_cold": 4.0}}))
    assert info.value.key == "plates.t_cold" and f"{t_sat:.6g}" in info.value.message
    with pytest.raises(FluidError, match="saturation line") as info:
        build_fluid(case_from_dict({**HELIUM_CASE, "plates": {"t_hot": 4.6, "t_cold": 4.5}}))  # 4.0 K < T_sat
    assert info.value.key == "fluid.helium.temperature_margin"
    assert f"must be below {4.5 - t_sat:.6g} K" in info.value.message
    with pytest.raises(FluidError) as info:
        build_fluid(helium_case(pressure=2e5))  # T_sat(2e5 Pa) = 5.02 K between the plates
    assert info.value.key == "plates.t_cold"
    with pytest.raises(FluidError, match="must be > 0 K") as info:
        build_fluid(helium_case(helium={"temperature_margin": 0.0}))
    assert info.value.key == "fluid.helium.temperature_margin"


def test_tabulated_transport_reaches_the_solver():
    """Per-particle mu, lambda in the solver are CoolProp's at each particle's T (walls too)."""
    from rbcsph.sph.particles import FLUID
    from rbcsph.build import build_simulation

    case = case_from_dict({**HELIUM_CASE, "cell": {"height": 0.01, "aspect_ratio": 1.0, "sides": "periodic"},
                           "initial": {"settle_time": 0.0}})
    sim = build_simulation(case, write=False)
    p = sim.solver.particles
    temperature, fluid = p.get("temperature"), p.get("kind") == FLUID
    mu, conductivity = p.get("viscosity"), p.get("conductivity")
    walls = ~fluid & (conductivity > 0)  # the plates
    assert np.ptp(temperature[fluid]) > 0.8 * (case.plates.t_hot - case.plates.t_cold)  # a conduction profile
    for where in (fluid, walls):
        picked = np.flatnonzero(where)[:: max(1, where.sum() // 12)]
        t = temperature[picked]
        np.testing.assert_allclose(mu[picked], coolprop("viscosity", t, P0), rtol=AGREEMENT)
        np.testing.assert_allclose(conductivity[picked], coolprop("conductivity", t, P0), rtol=AGREEMENT)
    sim.solver.step()  # and it steps
    assert np.all(np.isfinite(p.get("velocity")))
