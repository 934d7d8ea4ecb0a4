"""fit-eos: least-squares e(rho, s) from CoolProp states (thesis §3.2, Tables 3.2-3.3).

The error patterns are checked on the independent validation states of the default
window (T +- 1 %, p +- 5 % about 5 K, 1e5 Pa), the numbers of docs/helium.md.
"""

import json

import numpy as np
import pytest
import tomli_w
import tomllib
from CoolProp.CoolProp import PropsSI

from rbcsph.fluids import fit_eos
from rbcsph.config.case import load_case
from rbcsph.cli import main
from rbcsph.fluids.eos import PolynomialFit
from rbcsph.fluids.eos.polynomial import THESIS_HELIUM
from rbcsph.build.fluid import build_fluid
from rbcsph.fluids.model import FluidError

_fits = {}


def default_fit(order):
    if order not in _fits:
        _fits[order] = fit_eos.fit_eos(order=order)
    return _fits[order]


def test_thesis_tables_are_the_presets():
    names = {"e0": "e0", "alpha": "a", "beta": "b", "gamma": "c", "delta": "d", "epsilon": "e_ss"}
    assert {name: fit_eos.THESIS_COEFFICIENTS[name] for name in names} == {
        name: THESIS_HELIUM[preset] for name, preset in names.items()}


def test_quadratic_shows_the_thesis_pattern():
    """Energy and T fit best, c and c_V worst (Table 3.3's ranking of mean errors)."""
    result = default_fit(2)
    for sample in ("fit", "validation"):
        mean = {k: v["mean"] for k, v in result["errors"][sample].items()}
        ranked = sorted(mean, key=mean.get)
        assert set(ranked[:2]) == {"energy", "temperature"}, mean
        assert set(ranked[-2:]) == {"sound_speed", "heat_capacity_v"}, mean
    assert result["fitted_reference"]["temperature"] == pytest.approx(5.0, rel=1e-2)
    # reference-independent coefficients have the thesis's signs
    for name in ("gamma", "delta", "epsilon"):
        row = result["thesis_form"][name]
        assert row["fitted"] == row["hepak_zero"] and np.sign(row["fitted"]) == np.sign(row["thesis"])


def test_cubic_beats_every_mean_error_of_table_3_3():
    cubic, quadratic = default_fit(3), default_fit(2)
    for k, (_, thesis_mean) in fit_eos.THESIS_ERRORS.items():
        for sample in ("fit", "validation"):
            assert cubic["errors"][sample][k]["mean"] < thesis_mean, (k, sample)
            assert cubic["errors"][sample][k]["mean"] < quadratic["errors"][sample][k]["mean"], (k, sample)


def test_least_squares_recovers_a_polynomial_exactly():
    """Scaling and the expansion back to c_ij: exact data give the coefficients back."""
    exact = {(0, 0): 2.1e4, (1, 0): -600.0, (0, 1): -6.5, (1, 1): 0.26, (2, 0): -13.0, (0, 2): 7e-4,
             (3, 0): 0.8, (2, 1): 2.7e-3, (1, 2): 8e-5, (0, 3): 1.5e-7}
    rng = np.random.default_rng(3)
    states = {"density": rng.uniform(11.0, 12.6, 60), "entropy": rng.uniform(6150.0, 6280.0, 60)}
    states["energy"] = fit_eos.derivative(exact, states["density"], states["entropy"], 0, 0)
    fitted = fit_eos.least_squares(states, 3, 11.76, 6213.7)
    grid = np.meshgrid(np.linspace(11.0, 12.6, 5), np.linspace(6150.0, 6280.0, 5))
    for di, dj in ((0, 0), (1, 0), (0, 1), (2, 0), (0, 2)):  # e, and what T, p, c, c_V use
        np.testing.assert_allclose(fit_eos.derivative(fitted, *grid, di, dj), fit_eos.derivative(exact, *grid, di, dj),
                                   rtol=1e-7, atol=1e-9 * abs(fit_eos.derivative(exact, 11.8, 6213.7, di, dj)))


def test_shifted_reference_is_the_same_fluid():
    result = default_fit(2)
    coefficients = {(int(k[2]), int(k[3])): v for k, v in result["coefficients"].items()}
    ds, de = 3400.0, 9000.0
    shifted = fit_eos.shift_reference(coefficients, ds, de)
    rho, s = np.array([11.2, 11.8, 12.4]), np.array([6180.0, 6213.0, 6250.0])
    np.testing.assert_allclose(fit_eos.derivative(shifted, rho, s + ds, 0, 0),
                               fit_eos.derivative(coefficients, rho, s, 0, 0) + de, rtol=1e-12)
    for key in ((1, 1), (2, 0), (0, 2)):  # gamma, delta, epsilon do not see the zero of s
        assert shifted[key] == pytest.approx(coefficients[key], rel=1e-12)
    offsets = result["hepak_offsets"]  # CoolProp's NBP zero vs HEPAK's (about third-law) zero
    assert offsets["entropy"] > 0 and offsets["energy"] > 0
    assert result["reference"]["entropy"] == pytest.approx(PropsSI("S", "T", 5.0, "P", 1e5, "Helium"), rel=1e-10)


def test_samples_are_seeded_and_inside_the_window():
    a = fit_eos.fit_eos(order=2, samples=40, seed=5)
    b = fit_eos.fit_eos(order=2, samples=40, seed=5)
    c = fit_eos.fit_eos(order=2, samples=40, seed=6)
    assert a == b and a["coefficients"] != c["coefficients"]
    fit_states, validation = fit_eos.sample_states("Helium", 5.0, 1e5, 40, 0.01, 0.05, 5)
    for states in (fit_states, validation):
        assert np.all(np.abs(states["temperature"] / 5.0 - 1.0) <= 0.01)
        assert np.all(np.abs(states["pressure"] / 1e5 - 1.0) <= 0.05)
    assert not np.any(np.isin(fit_states["temperature"], validation["temperature"]))
    k = 7  # the states are CoolProp's
    assert fit_states["energy"][k] == pytest.approx(PropsSI("U", "T", fit_states["temperature"][k], "P",
                                                            fit_states["pressure"][k], "Helium"), rel=1e-10)


def test_bad_arguments_name_the_option():
    with pytest.raises(ValueError, match=r"--order: must be in \[2, 5\]"):
        fit_eos.fit_eos(order=1)
    with pytest.raises(ValueError, match=r"--samples: must be in \[20, 100000\] for order 3"):
        fit_eos.fit_eos(order=3, samples=12)
    with pytest.raises(ValueError, match="--window-pressure"):
        fit_eos.fit_eos(window_pressure=0.0)
    with pytest.raises(ValueError, match="crosses the saturation line"):
        fit_eos.fit_eos(temperature=4.3, window_pressure=0.3)  # T_sat(1.3e5 Pa) = 4.50 K


# --- coefficient files ------------------------------------------------------------------------
def write_case(directory, fit_file, t_hot=5.04, t_cold=4.99):
    case = {"dim": 2, "cell": {"height": 0.01, "aspect_ratio": 2.0, "sides": "periodic"},
            "resolution": {"particles_per_height": 16}, "plates": {"t_hot": t_hot, "t_cold": t_cold},
            "fluid": {"eos": "quadratic_fit", "viscosity": 1.39e-6, "conductivity": 0.0102,
                      "quadratic_fit": {"coefficients_file": fit_file}},
            "run": {"t_end": 1.0, "seed": 1}}
    path = directory / "case.toml"
    path.write_text(tomli_w.dumps(case))
    return path


def test_saved_cubic_fit_runs_as_the_case_eos(tmp_path, capsys):
    folder = tmp_path / "cases"
    folder.mkdir()
    assert main(["fit-eos", "--order", "3", "--save", str(folder / "helium_cubic.toml"), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["coefficients"] == default_fit(3)["coefficients"]  # the defaults of the CLI and the module
    case = load_case(write_case(folder, "helium_cubic.toml"))  # relative to the case file
    assert case.fluid.quadratic_fit.coefficients_file == str(folder / "helium_cubic.toml")
    model = build_fluid(case)
    eos = model.eos
    assert isinstance(eos, PolynomialFit) and eos.order == 3
    assert eos.temperature_range == pytest.approx(tuple(printed["validity"]["temperature"]))
    # the EOS a run uses is the fit that was judged: same T, p, c, c_V at the validation states
    _, validation = fit_eos.sample_states("Helium", 5.0, 1e5, 100, 0.01, 0.05, 0)
    inside = (validation["temperature"] > 4.951) & (validation["temperature"] < 5.049)
    rho, s = validation["density"][inside], validation["entropy"][inside]
    coefficients = {(int(k[2]), int(k[3])): v for k, v in printed["coefficients"].items()}
    expected = fit_eos.fitted_state(coefficients, rho, s)
    state = eos.evaluate(rho, s)
    for key in ("energy", "temperature", "pressure", "sound_speed", "heat_capacity_v"):
        np.testing.assert_allclose(state[key], expected[key], rtol=1e-10, err_msg=key)
    # its numbers are CoolProp's to the fit's accuracy (cubic: ~1e-4 in T, ~1e-2 in c_V)
    t_mean = 0.5 * (5.04 + 4.99)
    alpha = PropsSI("ISOBARIC_EXPANSION_COEFFICIENT", "T", t_mean, "P", model.reference_pressure, "Helium")
    assert model.expansion == pytest.approx(alpha, rel=0.02)
    assert model.reference_pressure == pytest.approx(1e5, rel=1e-4)


@pytest.mark.parametrize("content, inner_key", [
    (None, "no such file"),
    ("order = [", "invalid TOML"),
    ('format = "other"\nversion = 1', "format"),
    ("coefficients.c_x1 = 1.0", "coefficients.c_x1"),
    ("coefficients.c_40 = 1.0", "coefficients.c_40"),
    ('coefficients.c_11 = "big"', "coefficients.c_11"),
    ("reference.density = -1.0", "reference.density"),
    ("validity.temperature = [5.1, 4.9]", "validity.temperature"),
])
def test_bad_fit_files_name_file_and_key(tmp_path, content, inner_key):
    fit_path = tmp_path / "fit.toml"
    if content is not None:
        good = fit_eos.fit_file_text(default_fit(2))
        if content.startswith(("format", "order")):
            text = content
        else:  # a good file with one key replaced
            table, _, rest = content.partition(".")
            key, _, value = rest.partition(" = ")
            data = tomllib.loads(good)
            data[table][key] = tomllib.loads(f"v = {value}")["v"]
            text = tomli_w.dumps(data)
        fit_path.write_text(text)
    case = load_case(write_case(tmp_path, "fit.toml"))
    with pytest.raises(FluidError) as info:
        build_fluid(case)
    assert info.value.key == "fluid.quadratic_fit.coefficients_file"
    assert str(fit_path) in info.value.message and inner_key in info.value.message


def test_cli_prints_tables_and_rejects_bad_input(capsys):
    assert main(["fit-eos"]) == 0
    out = capsys.readouterr().out
    assert "T in [4.95, 5.05] K (+-1 %)" in out and "p in [95000, 105000] Pa (+-5 %)" in out
    for text in ("thesis T. 3.2", "epsilon", "Speed of sound", "Heat capacity c_V", "validation states"):
        assert text in out
    assert main(["fit-eos", "--order", "7"]) == 2
    assert "rbcsph: error: --order" in capsys.readouterr().err
    assert main(["fit-eos", "--fluid", "Helum"]) == 2
    assert "Helum" in capsys.readouterr().err

