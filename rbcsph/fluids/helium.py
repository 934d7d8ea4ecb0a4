"""CoolProp property tables along an isobar p0: the helium EOS and transport (docs/physics.md §4.3).

CoolProp is called here, in Python, once per table (and the table is cached on disk),
never inside a time step. Two uniform grids with the same node count:

* in specific entropy s, for :class:`rbcsph.fluids.eos.TableLaw` (the isobar law of the
  isobaric EOS, docs/physics.md §4.3): node temperatures T_j = T(s_j, p0) by Newton on
  CoolProp's own s(T, p0) (CoolProp's PS flash returns T with errors up to ~1e-9 relative,
  which the slope-based c_p = T / (dT/ds) would amplify ~1e3-fold), with rho, c_p and the exact
  slopes dT/ds = T/c_p, d rho/ds = -rho alpha T / c_p. The law's enthalpy is the exact
  integral of its T(s) from CoolProp's h at the first node, so dh/ds = T holds to
  round-off (thermodynamic consistency) and h matches CoolProp's h;
* in temperature T, for :class:`rbcsph.fluids.transport.TabulatedTransport` (mu, lambda) and
  for diagnostics (:meth:`IsobarTables.evaluate`: rho, c_p, s, h, mu, lambda, alpha, c).

Every CoolProp state has its density polished by Newton on p(rho, T) = p0 (see
:func:`_update`), so node data are smooth to round-off even near the critical point.

Accuracy is measured, not assumed: at build time CoolProp is also evaluated at two
points per cell (mid-cell, where a cubic Hermite's value error peaks, and t = 0.2113,
where its derivative error peaks, which c_p from dT/ds feels), the tables' NumPy
mirrors are compared with it, and the grid is refined (node spacing halved) until every
property agrees within ``ERROR_TARGET``. The measured errors travel with the table
(``IsobarTables.errors``). CoolProp's reference state is NBP (h = 0, s = 0.2 J/(kg K)
for the saturated liquid at 101325 Pa), unlike HEPAK's.

A table crossing the saturation line is refused (:class:`TableRangeError`).
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import warnings
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

FLUID = "Helium"
TABLE_FORMAT = 1  # bump when the cached arrays or their meaning change
NODES_PER_KELVIN = 100  # first try; refined until ERROR_TARGET is met (measured: docs/helium.md)
MIN_NODES = 11
MAX_NODES = 100_001
ERROR_TARGET = 1e-7  # max relative error at the check points (10x below the 1e-6 promised)
CHECK_POINTS = (0.5, 0.5 - 0.5 / math.sqrt(3.0))  # local cell coordinates, see module docstring
NEWTON_ITERATIONS = 60
NEWTON_TOLERANCE = 1e-14  # relative; CoolProp's s(T, p) itself is smooth to ~1e-13 relative
# quantities on the temperature grid, with their CoolProp AbstractState getters
PROPERTIES = ("density", "heat_capacity_p", "entropy", "enthalpy", "viscosity", "conductivity",
              "expansion", "sound_speed")
_GETTERS = ("rhomass", "cpmass", "smass", "hmass", "viscosity", "conductivity",
            "isobaric_expansion_coefficient", "speed_sound")
# the isobar law's node data on the entropy grid
LAW_KEYS = ("temperature", "density", "heat_capacity_p", "density_ds", "enthalpy")


class TableRangeError(ValueError):
    """A temperature range or pressure that CoolProp cannot tabulate as one smooth phase.

    ``side`` says which end is at fault: "low" or "high" (then ``limit`` [K] is the
    temperature it must not pass), "pressure", or None.
    """

    def __init__(self, message: str, side: str | None = None, limit: float | None = None):
        super().__init__(message)
        self.side, self.limit = side, limit


def coolprop_version() -> str:
    import CoolProp

    return str(CoolProp.__version__)


def cache_directory() -> Path:
    """``$RBCSPH_CACHE``, else ``$XDG_CACHE_HOME/rbcsph``, else ``~/.cache/rbcsph``."""
    if os.environ.get("RBCSPH_CACHE"):
        return Path(os.environ["RBCSPH_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "rbcsph"


def _state(fluid: str):
    import CoolProp

    try:
        return CoolProp.AbstractState("HEOS", fluid)
    except ValueError as error:
        raise TableRangeError(f"CoolProp does not know the fluid {fluid!r}: {error}") from None


def saturation_temperature(fluid: str, pressure: float) -> float | None:
    """T_sat(p) [K], or None at and above the critical pressure (no saturation line)."""
    import CoolProp

    state = _state(fluid)
    if pressure >= state.p_critical():
        return None
    state.update(CoolProp.PQ_INPUTS, pressure, 1.0)
    return float(state.T())


def check_isobar(fluid: str, pressure: float, t_min: float, t_max: float) -> None:
    """Raise :class:`TableRangeError` naming the allowed range if (p, [t_min, t_max]) is bad.

    Refused: t_min > t_max, temperatures or pressure outside CoolProp's range for the
    fluid, and a range containing the saturation temperature (two phases; near the
    critical point, p just below p_c, this is where c_p and alpha diverge).
    """
    state = _state(fluid)
    where = f"CoolProp {fluid} isobar table at p = {pressure:.6g} Pa"
    if not (math.isfinite(t_min) and math.isfinite(t_max) and t_min <= t_max):
        raise TableRangeError(f"{where}: need t_min <= t_max, got [{t_min:.6g}, {t_max:.6g}] K")
    if not 0.0 < pressure <= state.pmax():
        raise TableRangeError(f"{where}: pressure outside CoolProp's range (0, {state.pmax():.6g}] Pa", "pressure")
    for side, bad, limit in (("low", t_min < state.Tmin(), state.Tmin()), ("high", t_max > state.Tmax(), state.Tmax())):
        if bad:
            raise TableRangeError(f"{where}: [{t_min:.6g}, {t_max:.6g}] K is outside CoolProp's range "
                                  f"[{state.Tmin():.6g}, {state.Tmax():.6g}] K", side, limit)
    t_sat = saturation_temperature(fluid, pressure)
    if t_sat is not None and t_min <= t_sat <= t_max:
        side = "low" if t_max - t_sat >= t_sat - t_min else "high"  # the end on the minority side
        raise TableRangeError(
            f"{where}: [{t_min:.6g}, {t_max:.6g}] K crosses the saturation line (T_sat = {t_sat:.6g} K; "
            f"p_c = {state.p_critical():.6g} Pa, T_c = {state.T_critical():.6g} K): keep the whole range "
            f"above {t_sat:.6g} K (gas) or below it (liquid)", side, t_sat)


def _update(state, pressure: float, temperature: float) -> None:
    """Set ``state`` to (p, T): CoolProp's PT flash, then Newton on p(rho, T) = p0 with the
    explicit (rho, T) form of the EOS. The flash alone leaves a density error of up to
    ~1e-7 near the critical point (~1e-13 at 1e5 Pa, 5 K), which derivatives amplify."""
    import CoolProp

    state.update(CoolProp.PT_INPUTS, pressure, temperature)
    density = state.rhomass()
    for _ in range(NEWTON_ITERATIONS):
        state.update(CoolProp.DmassT_INPUTS, density, temperature)
        step = (state.p() - pressure) / state.first_partial_deriv(CoolProp.iP, CoolProp.iDmass, CoolProp.iT)
        density -= step
        if not abs(step) > 1e-15 * density:
            break
    state.update(CoolProp.DmassT_INPUTS, density, temperature)


def _properties(state, pressure: float, temperature) -> dict:
    """CoolProp's PROPERTIES at (p, T) for each T; TableRangeError if one is not finite."""
    temperature = np.atleast_1d(np.asarray(temperature, dtype=np.float64))
    out = np.empty((len(PROPERTIES), temperature.size))
    for k, t in enumerate(temperature):
        _update(state, pressure, float(t))
        out[:, k] = [getattr(state, getter)() for getter in _GETTERS]
    bad = ~np.isfinite(out)
    positive = [PROPERTIES.index(k) for k in ("density", "heat_capacity_p", "viscosity", "conductivity",
                                              "sound_speed")]
    bad[positive] |= out[positive] <= 0.0
    if np.any(bad):
        row, column = np.argwhere(bad)[0]
        raise TableRangeError(f"CoolProp gives {PROPERTIES[row]} = {out[row, column]!r} for {state.name()} "
                              f"at T = {temperature[column]:.8g} K, p = {pressure:.6g} Pa: no table there")
    return dict(zip(PROPERTIES, out))


def _temperature_of_entropy(state, pressure, entropy, grid_temperature, grid_entropy) -> np.ndarray:
    """T with CoolProp's s(T, p) = entropy: Newton (ds/dT = c_p / T) kept inside the bracket
    of the two T-grid nodes around each target, bisecting when a step leaves it (near the
    critical point c_p varies fast and plain Newton can oscillate)."""
    entropy = np.asarray(entropy, dtype=np.float64)
    upper = np.clip(np.searchsorted(grid_entropy, entropy), 1, len(grid_entropy) - 1)
    result = np.empty_like(entropy)
    for k, target in enumerate(entropy):
        low, high = float(grid_temperature[upper[k] - 1]), float(grid_temperature[upper[k]])
        t = float(np.interp(target, grid_entropy, grid_temperature))
        for _ in range(NEWTON_ITERATIONS):
            _update(state, pressure, t)
            error = state.smass() - target
            if error > 0.0:
                high = min(high, t)
            else:
                low = max(low, t)
            step = error * t / state.cpmass()
            t_next = t - step
            if not low <= t_next <= high:
                t_next = 0.5 * (low + high)
            converged = abs(t_next - t) <= NEWTON_TOLERANCE * t or high - low <= NEWTON_TOLERANCE * t
            t = t_next
            if converged:
                break
        else:
            raise RuntimeError(f"no temperature with s = {target:.10g} J/(kg K) at p = {pressure:g} Pa")
        result[k] = t
    return result


class _Hermite:
    """NumPy mirror of :class:`rbcsph.fluids.eos.interpolation.HermiteTable` (uniform grid, clamped)."""

    def __init__(self, x_min, dx, values, slopes):
        self.x_min, self.dx = float(x_min), float(dx)
        self.y, self.m = np.asarray(values, np.float64), np.asarray(slopes, np.float64)
        cells = dx * 0.5 * (self.y[:-1] + self.y[1:]) + dx**2 * (self.m[:-1] - self.m[1:]) / 12.0
        self.node_integrals = np.concatenate([[0.0], np.cumsum(cells)])

    def _locate(self, x):
        u = (np.clip(x, self.x_min, self.x_min + (len(self.y) - 1) * self.dx) - self.x_min) / self.dx
        j = np.minimum(np.floor(u).astype(int), len(self.y) - 2)
        return j, u - j, self.y[j], self.y[j + 1], self.dx * self.m[j], self.dx * self.m[j + 1]

    def value(self, x):
        _, t, y0, y1, m0, m1 = self._locate(x)
        return ((2 * t**3 - 3 * t**2 + 1) * y0 + (t**3 - 2 * t**2 + t) * m0
                + (-2 * t**3 + 3 * t**2) * y1 + (t**3 - t**2) * m1)

    def derivative(self, x):
        _, t, y0, y1, m0, m1 = self._locate(x)
        return ((6 * t**2 - 6 * t) * (y0 - y1) + (3 * t**2 - 4 * t + 1) * m0 + (3 * t**2 - 2 * t) * m1) / self.dx

    def integral(self, x):
        j, t, y0, y1, m0, m1 = self._locate(x)
        return self.node_integrals[j] + self.dx * (
            (0.5 * t**4 - t**3 + t) * y0 + (0.25 * t**4 - 2 * t**3 / 3 + 0.5 * t**2) * m0
            + (-0.5 * t**4 + t**3) * y1 + (0.25 * t**4 - t**3 / 3) * m1)


def _temperature_slopes(key: str, values: dict, step: float) -> np.ndarray:
    """d(property)/dT on the temperature grid: exact where CoolProp gives it, else 4th order.

    mu and lambda get the limited slopes of :class:`TabulatedTransport`, so that
    :meth:`IsobarTables.evaluate` and the solver's transport are the same cubic.
    """
    from rbcsph.fluids.eos.interpolation import monotone_slopes, uniform_derivative  # (imports Taichi)

    t = values["temperature"]
    exact = {"density": -values["density"] * values["expansion"],  # (d rho/dT)_p = -rho alpha
             "entropy": values["heat_capacity_p"] / t,  # (ds/dT)_p = c_p / T
             "enthalpy": values["heat_capacity_p"]}  # (dh/dT)_p = c_p
    if key in exact:
        return exact[key]
    slopes = uniform_derivative(values[key], step)
    return monotone_slopes(values[key], slopes, step) if key in ("viscosity", "conductivity") else slopes


class IsobarTables:
    """CoolProp properties of one fluid along the isobar ``pressure`` over a T range.

    Build with :func:`isobar_tables` (cached). Attributes are float64 arrays:

    temperature : (n,) uniform T grid [K] with ``on_temperature[key]`` for PROPERTIES
        (density kg/m^3, heat_capacity_p J/(kg K), entropy J/(kg K), enthalpy J/kg,
        viscosity Pa s, conductivity W/(m K), expansion 1/K, sound_speed m/s);
    entropy : (n,) uniform s grid [J/(kg K)] with ``on_entropy[key]`` for LAW_KEYS;
    errors : dict, measured max relative error vs CoolProp at the check points, per
        property (the law's "temperature", "density", "heat_capacity_p", "enthalpy" at
        given s and its "entropy" at given T, and every T-grid property as "grid_<key>").
    """

    def __init__(self, fluid, pressure, temperature, on_temperature, entropy, on_entropy, errors,
                 coolprop_version_used):
        self.fluid, self.pressure = str(fluid), float(pressure)
        self.temperature = np.asarray(temperature, np.float64)
        self.on_temperature = {k: np.asarray(on_temperature[k], np.float64) for k in PROPERTIES}
        self.entropy = np.asarray(entropy, np.float64)
        self.on_entropy = {k: np.asarray(on_entropy[k], np.float64) for k in LAW_KEYS}
        self.errors = {k: float(v) for k, v in errors.items()}
        self.coolprop_version = str(coolprop_version_used)
        self.n_nodes = len(self.temperature)
        self.temperature_range = (float(self.temperature[0]), float(self.temperature[-1]))
        self.entropy_range = (float(self.entropy[0]), float(self.entropy[-1]))
        step = (self.temperature_range[1] - self.temperature_range[0]) / (self.n_nodes - 1)
        values = {"temperature": self.temperature, **self.on_temperature}
        self._grid = {k: _Hermite(self.temperature[0], step, values[k], _temperature_slopes(k, values, step))
                      for k in PROPERTIES}
        self._law, self._transport = None, None

    def __repr__(self):
        (t0, t1), worst = self.temperature_range, max(self.errors.values(), default=math.nan)
        return (f"IsobarTables({self.fluid}, p={self.pressure:g} Pa, T in [{t0:g}, {t1:g}] K, "
                f"n={self.n_nodes}, max rel. error {worst:.1e}, CoolProp {self.coolprop_version})")

    def arrays(self) -> dict:
        """All node arrays, flat (for the cache file and identity checks)."""
        return {"temperature": self.temperature, "entropy_grid": self.entropy,
                **{f"t_{k}": v for k, v in self.on_temperature.items()},
                **{f"s_{k}": v for k, v in self.on_entropy.items()}}

    def evaluate(self, temperature) -> dict:
        """PROPERTIES at T [K] (NumPy cubic Hermite on the T grid); ValueError outside the table."""
        temperature = np.asarray(temperature, dtype=np.float64)
        low, high = self.temperature_range
        bad = ~np.isfinite(temperature) | (temperature < low) | (temperature > high)
        if np.any(bad):
            raise TableRangeError(f"{self!r}: temperature {temperature[bad].flat[0]:.8g} K outside the "
                                  f"table range [{low:.8g}, {high:.8g}] K")
        return {k: table.value(temperature) for k, table in self._grid.items()}

    def law(self):
        """The :class:`rbcsph.fluids.eos.TableLaw` of this isobar (built once; allocates Taichi fields)."""
        if self._law is None:
            from rbcsph.fluids.eos import TableLaw

            s, v = self.entropy, self.on_entropy
            self._law = TableLaw(s[0], (s[-1] - s[0]) / (len(s) - 1), v["temperature"], v["density"],
                                 v["heat_capacity_p"], density_ds=v["density_ds"], enthalpy_min=v["enthalpy"][0])
        return self._law

    def transport(self):
        """:class:`rbcsph.fluids.transport.TabulatedTransport` of mu(T), lambda(T) (built once)."""
        if self._transport is None:
            from rbcsph.fluids.transport import TabulatedTransport

            v = self.on_temperature
            self._transport = TabulatedTransport(self.temperature, v["viscosity"], v["conductivity"])
        return self._transport


def _entropy_grid(state, pressure, temperature, on_temperature) -> tuple[np.ndarray, dict]:
    """Uniform s grid between the end entropies and the law's node data on it."""
    n = len(temperature)
    s = on_temperature["entropy"]
    grid = s[0] + (s[-1] - s[0]) / (n - 1) * np.arange(n)
    t_nodes = _temperature_of_entropy(state, pressure, grid[1:-1], temperature, s)
    t_nodes = np.concatenate([[temperature[0]], t_nodes, [temperature[-1]]])  # the ends are exact
    props = _properties(state, pressure, t_nodes)
    law = {"temperature": t_nodes, "density": props["density"], "heat_capacity_p": props["heat_capacity_p"],
           "density_ds": -props["density"] * props["expansion"] * t_nodes / props["heat_capacity_p"],
           "enthalpy": props["enthalpy"]}
    return grid, law


def _relative(table, reference, floor=0.0) -> float:
    return float(np.max(np.abs(table - reference) / np.maximum(np.abs(reference), floor)))


def _measure_errors(state, tables: IsobarTables) -> dict:
    """Max relative errors of the tables' interpolants vs CoolProp at CHECK_POINTS of every cell."""
    errors = {}
    # the isobar law, on the s grid (the NumPy mirror of TableLaw's HermiteTables)
    s, v = tables.entropy, tables.on_entropy
    ds = (s[-1] - s[0]) / (len(s) - 1)
    t_law = _Hermite(s[0], ds, v["temperature"], v["temperature"] / v["heat_capacity_p"])
    rho_law = _Hermite(s[0], ds, v["density"], v["density_ds"])
    points = np.concatenate([s[:-1] + t * ds for t in CHECK_POINTS])
    t_grid, s_of_t_grid = tables.temperature, tables.on_temperature["entropy"]
    t_exact = _temperature_of_entropy(state, tables.pressure, points, t_grid, s_of_t_grid)
    reference = _properties(state, tables.pressure, t_exact)
    temperature = t_law.value(points)
    errors["temperature"] = _relative(temperature, t_exact)
    errors["density"] = _relative(rho_law.value(points), reference["density"])
    errors["heat_capacity_p"] = _relative(temperature / t_law.derivative(points), reference["heat_capacity_p"])
    enthalpy = v["enthalpy"][0] + t_law.integral(points)
    spread = np.ptp(tables.on_temperature["enthalpy"])  # h (or s) may pass 0 in some ranges
    errors["enthalpy"] = _relative(enthalpy, reference["enthalpy"], spread)
    # s at given T is off by (c_p / T) dT, dT the law's temperature error at given s
    entropy_error = np.abs(temperature - t_exact) * reference["heat_capacity_p"] / t_exact
    errors["entropy"] = float(np.max(entropy_error / np.maximum(np.abs(points), np.ptp(s))))
    # the temperature grid (transport and diagnostics)
    t = tables.temperature
    dt = (t[-1] - t[0]) / (len(t) - 1)
    points = np.concatenate([t[:-1] + c * dt for c in CHECK_POINTS])
    reference = _properties(state, tables.pressure, points)
    table = tables.evaluate(points)
    for k in PROPERTIES:
        floor = np.ptp(tables.on_temperature[k]) if k in ("entropy", "enthalpy") else 0.0
        errors[f"grid_{k}"] = _relative(table[k], reference[k], floor)
    return errors


def build_tables(pressure: float, temperature_range, fluid: str = FLUID, n_nodes: int | None = None,
                 target: float = ERROR_TARGET) -> IsobarTables:
    """Call CoolProp and build the tables, halving the node spacing until every measured
    error is below ``target`` (from ``n_nodes``, default NODES_PER_KELVIN per kelvin)."""
    t_min, t_max = (float(t) for t in temperature_range)
    check_isobar(fluid, pressure, t_min, t_max)
    if not t_max > t_min:
        raise TableRangeError(f"CoolProp {fluid} isobar table: need t_min < t_max, got [{t_min:.6g}, {t_max:.6g}] K")
    state = _state(fluid)
    n = n_nodes if n_nodes is not None else max(MIN_NODES, math.ceil(NODES_PER_KELVIN * (t_max - t_min)) + 1)
    previous = math.inf
    while True:
        temperature = np.linspace(t_min, t_max, n)
        on_temperature = _properties(state, pressure, temperature)
        entropy, on_entropy = _entropy_grid(state, pressure, temperature, on_temperature)
        tables = IsobarTables(fluid, pressure, temperature, on_temperature, entropy, on_entropy, {},
                              coolprop_version())
        tables.errors.update(_measure_errors(state, tables))
        worst = max(tables.errors.values())
        if worst <= target:
            return tables
        # A jump in a CoolProp correlation (e.g. liquid helium's conductivity at 3.5 K) does
        # not shrink with the spacing: stop there instead of refining forever. (Near an
        # extremum of mu or lambda the limited slopes converge slowly, by ~2x a halving.)
        if 2 * n - 1 > MAX_NODES or worst > 0.8 * previous:
            key = max(tables.errors, key=tables.errors.get)
            warnings.warn(f"{tables!r}: {key} agrees with CoolProp only to {worst:.2g} (target {target:g}); "
                          f"CoolProp's correlation may not be smooth in this range", stacklevel=2)
            return tables
        previous, n = worst, 2 * n - 1


def _cache_key(fluid, pressure, t_min, t_max, n_nodes, target) -> dict:
    return {"format": TABLE_FORMAT, "fluid": fluid, "pressure": repr(float(pressure)), "t_min": repr(float(t_min)),
            "t_max": repr(float(t_max)), "n_nodes": n_nodes, "target": repr(float(target)),
            "coolprop": coolprop_version()}


def cache_path(key: dict, directory=None) -> Path:
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:20]
    return Path(directory or cache_directory()) / f"{key['fluid'].lower()}_isobar_{digest}.npz"


def _load(path: Path, key: dict) -> IsobarTables:
    """Tables from a cache file; any damage or key mismatch raises (and the caller rebuilds)."""
    from rbcsph.output.files import load_arrays

    arrays, metadata = load_arrays(path)
    if metadata.get("key") != key:
        raise ValueError("cache key mismatch")
    t = arrays["temperature"]
    names = ["entropy_grid", *(f"t_{k}" for k in PROPERTIES), *(f"s_{k}" for k in LAW_KEYS)]
    if t.ndim != 1 or len(t) < MIN_NODES or any(arrays[k].shape != t.shape for k in names):
        raise ValueError("inconsistent array shapes")
    if not all(np.all(np.isfinite(arrays[k])) for k in ["temperature", *names]):
        raise ValueError("non-finite values")
    return IsobarTables(key["fluid"], float(key["pressure"]), t, {k: arrays[f"t_{k}"] for k in PROPERTIES},
                        arrays["entropy_grid"], {k: arrays[f"s_{k}"] for k in LAW_KEYS}, metadata["errors"],
                        key["coolprop"])


def isobar_tables(pressure: float, temperature_range, fluid: str = FLUID, n_nodes: int | None = None,
                  target: float = ERROR_TARGET, cache: bool = True, directory=None) -> IsobarTables:
    """Tables of ``fluid`` on the isobar ``pressure`` [Pa] over ``temperature_range`` [K].

    Read from the cache (:func:`cache_directory`, one npz per key: fluid, pressure,
    T range, requested node count, error target, CoolProp version) when there; else
    built by :func:`build_tables` and written atomically. A damaged cache file is
    rebuilt. Raises :class:`TableRangeError` for a range that crosses saturation or
    leaves CoolProp's range.
    """
    t_min, t_max = (float(t) for t in temperature_range)
    check_isobar(fluid, pressure, t_min, t_max)
    key = _cache_key(fluid, pressure, t_min, t_max, n_nodes, target)
    path = cache_path(key, directory)
    if cache and path.exists():
        try:
            return _load(path, key)
        except Exception as error:  # noqa: BLE001 - any damage means: rebuild
            log.warning("rebuilding the damaged property cache %s (%s: %s)", path, type(error).__name__, error)
    tables = build_tables(pressure, (t_min, t_max), fluid, n_nodes, target)
    if cache:
        from rbcsph.output.files import save_checkpoint

        try:
            save_checkpoint(path, tables.arrays(), {"key": key, "errors": tables.errors})
        except OSError as error:  # a read-only home must not stop a run
            log.warning("cannot write the property cache %s: %s", path, error)
    return tables
