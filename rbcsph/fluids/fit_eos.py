"""Least-squares fits e(rho, s) to CoolProp states: the thesis's procedure (docs/physics.md §4.2).

The thesis (§3.2, eqs (3.6)-(3.7), Tables 3.2-3.3) sampled ~100 HEPAK states around
T = 5 K, p = 1e5 Pa, fitted the specific energy as a quadratic in density and specific
entropy, and judged the fit by the errors of e, T = de/ds, p = rho^2 de/drho,
c = sqrt((dp/drho)_s) and c_V = T / (d^2e/ds^2). Here CoolProp replaces HEPAK:

    e(rho, s) = sum_{i+j <= order} c_ij rho^i s^j   (SI: e J/kg, rho kg/m^3, s J/(kg K)).

The least squares runs in scaled variables x = (rho - rho_ref)/rho_scale,
y = (s - s_ref)/s_scale (s ~ 6e3 J/(kg K) against a window of ~1e2: unscaled columns
rho^i s^j would be nearly collinear); the polynomial is then expanded into the
unscaled c_ij that :class:`rbcsph.fluids.eos.PolynomialFit` evaluates, and all errors are
computed from those c_ij, i.e. from what a run uses.

HEPAK and CoolProp put the zeros of e and s in different places (CoolProp: the
saturated liquid at 101325 Pa, NBP; HEPAK's s = 9672 J/(kg K) at 5 K is about the
third-law value): a constant shift of s changes the thesis's alpha, beta and e0 but not
gamma, delta, epsilon, and no error except the energy's (a relative error whose
denominator moves with the zero of e). :func:`hepak_offsets` estimates the shift.

No Taichi here: ``python -m rbcsph fit-eos`` needs CoolProp and NumPy only.
"""

from __future__ import annotations

import math
import re
from math import comb
from pathlib import Path

import numpy as np
import tomllib

from rbcsph.fluids.helium import FLUID, TableRangeError, _state, _update, check_isobar, coolprop_version

FILE_FORMAT = "rbcsph-eos-fit"
FILE_VERSION = 1
MAX_ORDER = 5
DEFAULT_SAMPLES = 100
DEFAULT_WINDOW_TEMPERATURE = 0.01  # relative half-width: T in T0 (1 +- 0.01)
DEFAULT_WINDOW_PRESSURE = 0.05  # p in p0 (1 +- 0.05)
QUANTITIES = ("energy", "temperature", "pressure", "sound_speed", "heat_capacity_v")
LABELS = {"energy": "Energy", "temperature": "Temperature", "pressure": "Pressure",
          "sound_speed": "Speed of sound", "heat_capacity_v": "Heat capacity c_V"}
# thesis Table 3.2 (= rbcsph.fluids.eos.polynomial.THESIS_HELIUM, repeated here without Taichi;
# tests/test_fit_eos.py holds them equal) and its (3.6) names for (i, j) = powers of (rho, s)
THESIS_COEFFICIENTS = {"e0": 8.4539e4, "alpha": -1.4338e1, "beta": -2.6828e3, "gamma": 3.7663e-1,
                       "delta": -1.2070e1, "epsilon": 7.7031e-4}
THESIS_NAMES = {(0, 0): "e0", (0, 1): "alpha", (1, 0): "beta", (1, 1): "gamma", (2, 0): "delta",
                (0, 2): "epsilon"}
THESIS_REFERENCE_DENSITY = 11.78  # kg/m^3, thesis Table 3.1
THESIS_REFERENCE_TEMPERATURE = 5.0  # K
# thesis Table 3.3: (max, mean) percent error of the quadratic fit
THESIS_ERRORS = {"energy": (0.125, 0.045), "temperature": (4.025, 0.982), "pressure": (6.101, 2.249),
                 "sound_speed": (4.372, 3.219), "heat_capacity_v": (26.077, 14.538)}


class FitFileError(ValueError):
    """A coefficient file that cannot be used; the message names the file and the key."""


def terms(order: int) -> list[tuple[int, int]]:
    """(i, j) with i + j <= order, by degree, as in (3.6)."""
    return [(i, degree - i) for degree in range(order + 1) for i in range(degree, -1, -1)]


def _check_arguments(temperature, pressure, order, samples, window_temperature, window_pressure):
    def need(ok, key, text):
        if not ok:
            raise ValueError(f"{key}: {text}")

    need(math.isfinite(temperature) and temperature > 0, "--temperature", f"must be > 0 K (got {temperature!r})")
    need(math.isfinite(pressure) and pressure > 0, "--pressure", f"must be > 0 Pa (got {pressure!r})")
    need(isinstance(order, int) and 2 <= order <= MAX_ORDER, "--order", f"must be in [2, {MAX_ORDER}] (got {order!r})")
    n_terms = len(terms(order)) if isinstance(order, int) else 0
    need(isinstance(samples, int) and 2 * n_terms <= samples <= 100_000, "--samples",
         f"must be in [{2 * n_terms}, 100000] for order {order} ({n_terms} coefficients; got {samples!r})")
    need(0 < window_temperature < 0.5, "--window-temperature", f"must be in (0, 0.5) (got {window_temperature!r})")
    need(0 < window_pressure < 0.5, "--window-pressure", f"must be in (0, 0.5) (got {window_pressure!r})")


def check_window(fluid, t_range, p_range) -> None:
    """Raise ValueError if the (T, p) window leaves CoolProp's range or straddles saturation."""
    try:
        for pressure in p_range:
            check_isobar(fluid, pressure, *t_range)
    except TableRangeError as error:
        raise ValueError(f"sampling window T in [{t_range[0]:.6g}, {t_range[1]:.6g}] K, p in "
                         f"[{p_range[0]:.6g}, {p_range[1]:.6g}] Pa: {error}") from None
    state = _state(fluid)
    p_critical = state.p_critical()
    # T_sat(p) rises with p: the window holds one phase iff [T_sat(p_lo), T_sat(p_hi)] misses [T_lo, T_hi]
    import CoolProp

    saturation = []
    for pressure in p_range:
        if pressure < p_critical:
            state.update(CoolProp.PQ_INPUTS, pressure, 1.0)
            saturation.append(state.T())
        else:
            saturation.append(state.T_critical())
    if p_range[0] < p_critical and saturation[0] <= t_range[1] and saturation[1] >= t_range[0]:
        raise ValueError(f"sampling window T in [{t_range[0]:.6g}, {t_range[1]:.6g}] K, p in "
                         f"[{p_range[0]:.6g}, {p_range[1]:.6g}] Pa crosses the saturation line "
                         f"(T_sat from {saturation[0]:.6g} to {saturation[1]:.6g} K over the window): "
                         f"narrow --window-temperature/--window-pressure or move the state")


def coolprop_states(fluid, temperature, pressure) -> dict:
    """CoolProp's rho, e, s, c, c_V (and the given T, p) at each (T, p) pair."""
    state = _state(fluid)
    temperature, pressure = (np.asarray(a, dtype=np.float64) for a in np.broadcast_arrays(temperature, pressure))
    keys = {"density": "rhomass", "energy": "umass", "entropy": "smass", "sound_speed": "speed_sound",
            "heat_capacity_v": "cvmass"}
    out = {k: np.empty(temperature.shape) for k in keys}
    for index in np.ndindex(temperature.shape):
        _update(state, float(pressure[index]), float(temperature[index]))
        for k, getter in keys.items():
            out[k][index] = getattr(state, getter)()
    return {"temperature": temperature, "pressure": pressure, **out}


def sample_states(fluid, temperature, pressure, samples, window_temperature, window_pressure, seed) -> tuple:
    """Seeded uniform samples of the window: (fit states, validation states), independent."""
    rng = np.random.default_rng(seed)
    draws = rng.uniform(-1.0, 1.0, size=(2, 2, samples))  # (fit/validation, T/p, sample)
    sets = []
    for t_unit, p_unit in draws:
        sets.append(coolprop_states(fluid, temperature * (1.0 + window_temperature * t_unit),
                                    pressure * (1.0 + window_pressure * p_unit)))
    return sets[0], sets[1]


def least_squares(states, order, reference_density, reference_entropy) -> dict:
    """c_ij of the least-squares polynomial e(rho, s) (unscaled SI, see the module docstring)."""
    rho_scale = max(np.ptp(states["density"]) / 2.0, 1e-12 * reference_density)
    s_scale = max(np.ptp(states["entropy"]) / 2.0, 1e-12 * abs(reference_entropy) + 1e-12)
    x = (states["density"] - reference_density) / rho_scale
    y = (states["entropy"] - reference_entropy) / s_scale
    powers = terms(order)
    design = np.stack([x**i * y**j for i, j in powers], axis=1)
    energy_shift = float(np.mean(states["energy"]))
    scaled, *_ = np.linalg.lstsq(design, states["energy"] - energy_shift, rcond=None)
    scaled[0] += energy_shift
    # expand k_ij ((rho - rho_r)/R)^i ((s - s_r)/S)^j into sum c_ab rho^a s^b
    coefficients = {key: 0.0 for key in powers}
    for (i, j), k in zip(powers, scaled):
        for a in range(i + 1):
            for b in range(j + 1):
                coefficients[(a, b)] += (k / (rho_scale**i * s_scale**j) * comb(i, a) * comb(j, b)
                                         * (-reference_density) ** (i - a) * (-reference_entropy) ** (j - b))
    return coefficients


def derivative(coefficients, rho, s, di: int, dj: int):
    """d^(di+dj) e / drho^di ds^dj of sum c_ij rho^i s^j (the sums PolynomialFit evaluates)."""
    total = np.zeros(np.broadcast(rho, s).shape)
    for (i, j), c in coefficients.items():
        if i >= di and j >= dj and c != 0.0:
            factor = math.perm(i, di) * math.perm(j, dj)
            total = total + c * factor * rho ** (i - di) * s ** (j - dj)
    return total


def fitted_state(coefficients, rho, s) -> dict:
    """e, T, p, c, c_V of the fit at (rho, s) by (3.7) (c^2 <= 0 gives c = NaN)."""
    e_rho = derivative(coefficients, rho, s, 1, 0)
    c2 = 2.0 * rho * e_rho + rho**2 * derivative(coefficients, rho, s, 2, 0)
    temperature = derivative(coefficients, rho, s, 0, 1)
    with np.errstate(invalid="ignore"):
        sound_speed = np.where(c2 > 0.0, np.sqrt(np.abs(c2)), np.nan)
    return {"energy": derivative(coefficients, rho, s, 0, 0), "temperature": temperature,
            "pressure": rho**2 * e_rho, "sound_speed": sound_speed,
            "heat_capacity_v": temperature / derivative(coefficients, rho, s, 0, 2)}


def percent_errors(coefficients, states) -> dict:
    """{quantity: {"max", "mean"}} of 100 |fit - CoolProp| / |CoolProp| over the states (Table 3.3)."""
    fitted = fitted_state(coefficients, states["density"], states["entropy"])
    errors = {}
    for k in QUANTITIES:
        relative = 100.0 * np.abs(fitted[k] - states[k]) / np.abs(states[k])
        relative = np.where(np.isfinite(relative), relative, np.inf)  # c^2 <= 0: no sound speed at all
        errors[k] = {"max": float(relative.max()), "mean": float(relative.mean())}
    return errors


def hepak_offsets(reference_density, reference_entropy, reference_energy) -> dict:
    """Estimated (s, e) shifts from CoolProp's to HEPAK's zero at the reference state.

    HEPAK is not available, so the thesis's own fit stands in: its s at the reference
    density with T = 5 K, and its e there (uncertain by its own T error, ~1 %, i.e. ~30
    J/(kg K) in s).
    """
    k = THESIS_COEFFICIENTS
    s_thesis = (THESIS_REFERENCE_TEMPERATURE - k["alpha"] - k["gamma"] * reference_density) / (2 * k["epsilon"])
    thesis = {key: k[name] for key, name in THESIS_NAMES.items()}
    e_thesis = float(derivative(thesis, reference_density, s_thesis, 0, 0))
    return {"entropy": float(s_thesis - reference_entropy), "energy": e_thesis - reference_energy}


def shift_reference(coefficients, entropy_shift, energy_shift) -> dict:
    """c_ij of e'(rho, s') = e(rho, s' - entropy_shift) + energy_shift (another zero of s, e)."""
    shifted = {key: 0.0 for key in coefficients}
    for (i, j), c in coefficients.items():
        for b in range(j + 1):
            shifted[(i, b)] += c * comb(j, b) * (-entropy_shift) ** (j - b)
    shifted[(0, 0)] += energy_shift
    return shifted


def fit_eos(fluid: str = FLUID, temperature: float = 5.0, pressure: float = 1e5, order: int = 2,
            samples: int = DEFAULT_SAMPLES, window_temperature: float = DEFAULT_WINDOW_TEMPERATURE,
            window_pressure: float = DEFAULT_WINDOW_PRESSURE, seed: int = 0) -> dict:
    """Sample, fit and judge e(rho, s) about (temperature [K], pressure [Pa]).

    Returns a JSON-ready dict: the window, the reference state, ``coefficients``
    ({"c_ij": value}, i the power of rho, j of s), for order 2 also ``thesis_form``
    (the (3.6) names, as fitted and shifted to HEPAK's zero, next to Table 3.2), and
    ``errors`` ({"fit"/"validation": {quantity: {"max", "mean"}}} in percent) next
    to ``thesis_errors`` (Table 3.3). The validation states are a second, independent
    draw of as many states from the same seeded generator.
    """
    _check_arguments(temperature, pressure, order, samples, window_temperature, window_pressure)
    t_range = (temperature * (1 - window_temperature), temperature * (1 + window_temperature))
    p_range = (pressure * (1 - window_pressure), pressure * (1 + window_pressure))
    check_window(fluid, t_range, p_range)
    reference = {k: float(v) for k, v in coolprop_states(fluid, temperature, pressure).items()}
    fit_states, validation_states = sample_states(fluid, temperature, pressure, samples, window_temperature,
                                                  window_pressure, seed)
    coefficients = least_squares(fit_states, order, reference["density"], reference["entropy"])
    fitted_reference = fitted_state(coefficients, reference["density"], reference["entropy"])
    densities = np.concatenate([fit_states["density"], validation_states["density"]])
    result = {
        "fluid": fluid, "source": f"CoolProp {coolprop_version()}", "order": order, "samples": samples,
        "seed": seed,
        "window": {"temperature": list(t_range), "pressure": list(p_range),
                   "relative_temperature": window_temperature, "relative_pressure": window_pressure},
        "reference": reference,
        "fitted_reference": {k: float(v) for k, v in fitted_reference.items()},
        "validity": {"temperature": list(t_range), "density": [float(densities.min()), float(densities.max())]},
        "coefficients": {f"c_{i}{j}": float(c) for (i, j), c in coefficients.items()},
        "errors": {"fit": percent_errors(coefficients, fit_states),
                   "validation": percent_errors(coefficients, validation_states)},
        "thesis_errors": {k: {"max": v[0], "mean": v[1]} for k, v in THESIS_ERRORS.items()},
    }
    if order == 2:
        offsets = hepak_offsets(reference["density"], reference["entropy"], reference["energy"])
        shifted = shift_reference(coefficients, offsets["entropy"], offsets["energy"])
        result["hepak_offsets"] = offsets
        result["thesis_form"] = {name: {"fitted": coefficients[key], "hepak_zero": shifted[key],
                                        "thesis": THESIS_COEFFICIENTS[name]} for key, name in THESIS_NAMES.items()}
    return result


# -- report ----------------------------------------------------------------------------------
def format_fit(result: dict) -> str:
    """The printed report of :func:`fit_eos`: window, coefficients, error table."""
    w, r, order = result["window"], result["reference"], result["order"]
    lines = [
        (f"fit-eos: {result['fluid']} ({result['source']}), e(rho, s) = sum_(i+j<={order}) c_ij rho^i s^j "
         f"(SI: e J/kg, rho kg/m^3, s J/(kg K))"),
        (f"reference state: T = {r['temperature']:g} K, p = {r['pressure']:g} Pa: rho = {r['density']:.6g} kg/m^3, "
         f"s = {r['entropy']:.6g} J/(kg K), e = {r['energy']:.6g} J/kg, c = {r['sound_speed']:.5g} m/s, "
         f"c_V = {r['heat_capacity_v']:.5g} J/(kg K)"),
        (f"window: T in [{w['temperature'][0]:.6g}, {w['temperature'][1]:.6g}] K "
         f"(+-{100 * w['relative_temperature']:g} %), p in [{w['pressure'][0]:.6g}, {w['pressure'][1]:.6g}] Pa "
         f"(+-{100 * w['relative_pressure']:g} %); {result['samples']} fit states + {result['samples']} "
         f"independent validation states, uniform, seed {result['seed']}"),
        "",
    ]
    if order == 2:
        offsets = result["hepak_offsets"]
        lines += [
            ("Coefficients in the thesis's form (3.6): e = e0 + alpha s + beta rho + gamma s rho + delta rho^2 "
             "+ epsilon s^2"),
            (f"  (HEPAK zero: s and e shifted by {offsets['entropy']:+.6g} J/(kg K) and {offsets['energy']:+.6g} J/kg, "
             "estimated from the thesis fit at this rho and T; gamma, delta, epsilon do not depend on the zero)"),
            f"  {'':8} {'CoolProp fit':>14} {'at HEPAK zero':>14} {'thesis T. 3.2':>14}",
        ]
        for name, row in result["thesis_form"].items():
            lines.append(f"  {name:8} {row['fitted']:14.5e} {row['hepak_zero']:14.5e} {row['thesis']:14.5e}")
    else:
        lines.append("Coefficients c_ij (i: power of rho, j: power of s):")
        for key, value in result["coefficients"].items():
            lines.append(f"  {key:8} {value:24.16e}")
    lines += ["", f"Errors [%] (Table 3.3), {'fit states':>19} {'validation states':>19} {'thesis Table 3.3':>19}",
              f"  {'':18} {'max':>9} {'mean':>9} {'max':>9} {'mean':>9} {'max':>9} {'mean':>9}"]
    for k in QUANTITIES:
        fit, check, thesis = (result["errors"]["fit"][k], result["errors"]["validation"][k],
                              result["thesis_errors"][k])
        cells = " ".join(f"{v:9.3g}" for v in (fit["max"], fit["mean"], check["max"], check["mean"],
                                                thesis["max"], thesis["mean"]))
        lines.append(f"  {LABELS[k]:18} {cells}")
    if order == 2:
        lines.append("  (energy errors are relative to e, whose zero differs: CoolProp's e here is "
                     f"{r['energy']:.5g} J/kg, HEPAK's about {r['energy'] + result['hepak_offsets']['energy']:.5g})")
    return "\n".join(lines)


# -- coefficient files ---------------------------------------------------------------------------
def fit_file_text(result: dict) -> str:
    """TOML of a fit that ``fluid.quadratic_fit.coefficients_file`` reads (:func:`load_fit_file`)."""
    import tomli_w

    r = result["reference"]
    data = {
        "format": FILE_FORMAT, "version": FILE_VERSION, "fluid": result["fluid"], "source": result["source"],
        "order": result["order"],
        "reference": {"temperature": r["temperature"], "pressure": r["pressure"], "density": r["density"],
                      "entropy": r["entropy"]},
        "validity": {"temperature": result["validity"]["temperature"], "density": result["validity"]["density"]},
        "coefficients": result["coefficients"],
        "window": result["window"], "samples": result["samples"], "seed": result["seed"],
        "mean_percent_errors": {k: v["mean"] for k, v in result["errors"]["validation"].items()},
    }
    header = (f"# e(rho, s) = sum c_ij rho^i s^j (e J/kg, rho kg/m^3, s J/(kg K)), written by "
              f"`python -m rbcsph fit-eos` from {result['source']}.\n"
              "# Use it in a case: [fluid] eos = \"quadratic_fit\"; [fluid.quadratic_fit] coefficients_file = "
              "\"<this file>\" (relative to the case file).\n")
    return header + tomli_w.dumps(data)


def save_fit_file(result: dict, path) -> Path:
    from rbcsph.output.files import atomic_write_bytes

    path = Path(path)
    atomic_write_bytes(path, fit_file_text(result).encode())
    return path


def _number_pair(data, table, key, file, positive=False):
    value = data[table].get(key)
    key = f"{table}.{key}"
    if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, (int, float)) and
                                                                 not isinstance(v, bool) for v in value)):
        raise FitFileError(f"{file}: {key}: must be an array of two numbers [low, high] (got {value!r})")
    low, high = (float(v) for v in value)
    if not (math.isfinite(low) and math.isfinite(high) and low < high and (low > 0 or not positive)):
        raise FitFileError(f"{file}: {key}: need {'0 < ' if positive else ''}low < high (got {value!r})")
    return low, high


def load_fit_file(path) -> dict:
    """Read a coefficient file: {order, coefficients {(i, j): c}, reference_density,
    reference_entropy, temperature_range, density_range}. FitFileError names file and key."""
    file = str(path)
    try:
        with open(path, "rb") as stream:
            data = tomllib.load(stream)
    except FileNotFoundError:
        raise FitFileError(f"{file}: no such file") from None
    except tomllib.TOMLDecodeError as error:
        raise FitFileError(f"{file}: invalid TOML: {error}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise FitFileError(f"{file}: cannot read: {error}") from None
    if data.get("format") != FILE_FORMAT or data.get("version") != FILE_VERSION:
        raise FitFileError(f"{file}: format: not an rbcsph fit file (need format = {FILE_FORMAT!r}, "
                           f"version = {FILE_VERSION}; write one with `python -m rbcsph fit-eos --save`)")
    order = data.get("order")
    if not (isinstance(order, int) and not isinstance(order, bool) and 2 <= order <= 9):
        raise FitFileError(f"{file}: order: must be an integer in [2, 9] (got {order!r})")
    for table in ("reference", "validity", "coefficients"):
        if not isinstance(data.get(table), dict):
            raise FitFileError(f"{file}: {table}: missing table [{table}]")
    reference = {}
    for key, positive in (("density", True), ("entropy", False)):
        value = data["reference"].get(key)
        if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
                and (value > 0 or not positive)):
            raise FitFileError(f"{file}: reference.{key}: must be a finite number{' > 0' if positive else ''} "
                               f"(got {value!r})")
        reference[key] = float(value)
    temperature_range = _number_pair(data, "validity", "temperature", file, positive=True)
    density_range = _number_pair(data, "validity", "density", file, positive=True)
    coefficients = {}
    for key, value in data["coefficients"].items():
        match = re.fullmatch(r"c_(\d)(\d)", key)
        if match is None:
            raise FitFileError(f"{file}: coefficients.{key}: unknown key (expected c_ij, i the power of rho, "
                               f"j of s)")
        i, j = int(match[1]), int(match[2])
        if i + j > order:
            raise FitFileError(f"{file}: coefficients.{key}: degree {i + j} exceeds order = {order}")
        if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)):
            raise FitFileError(f"{file}: coefficients.{key}: must be a finite number (got {value!r})")
        coefficients[(i, j)] = float(value)
    if coefficients.get((0, 2), 0.0) == 0.0 and order == 2:
        raise FitFileError(f"{file}: coefficients.c_02: must be != 0 (c_V = T / (2 c_02))")
    return {"order": order, "coefficients": coefficients, "reference_density": reference["density"],
            "reference_entropy": reference["entropy"], "temperature_range": temperature_range,
            "density_range": density_range}
