"""Case files: a TOML description of one Rayleigh-Benard run, validated.

A case file is read into a frozen, typed :class:`Case`. Every key, its unit,
range and default is declared once, in the section models below (see each
``Field(description=...)``). A few defaults depend on other keys; they are
filled in by :func:`_resolve`, so that a loaded ``Case`` holds no "auto" gaps:

* ``name``: the file stem (``"case"`` for a dict without a file);
* ``cell.depth_ratio`` (3-D): ``cell.aspect_ratio``;
* ``fluid.quadratic_fit`` / ``fluid.helium``: the default table for that EOS;
  ``fluid.quadratic_fit.preset``: ``"thesis_helium"`` without a coefficients file;
  ``fluid.quadratic_fit.coefficients_file``: made absolute, relative to the case file;
* ``output.interval``: ``run.t_end / 20``;
* ``output.directory``: ``{name}`` replaced by the case name.

Sentinels that need the kernel or the EOS stay as documented values
(``resolution.wall_layers = 0``, ``numerics.lennard_jones_strength = 0``,
``fluid.reference_temperature = None``, ``numerics.sound_speed_factor`` and
``numerics.background_pressure_factor = None``: chosen by
:func:`rbcsph.fluids.model.build_fluid` from the physics.md §4 limits). A minimal case::

    dim = 2
    [cell]
    aspect_ratio = 2.0
    sides = "periodic"
    [resolution]
    particles_per_height = 64
    [plates]
    t_hot = 301.0
    t_cold = 299.0
    [fluid]
    eos = "linear"
    expansion = 2e-3
    rayleigh = 1e4
    prandtl = 0.71
    [run]
    t_end = 50.0
    seed = 1

Every problem is reported as one :class:`CaseError` line naming the file and
the dotted key. This module must stay importable without Taichi.
"""

from __future__ import annotations

import copy
import difflib
import os
import tomllib
import typing
from pathlib import Path
from typing import Annotated, Literal

import annotated_types as at
import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from rbcsph.setup.lattice import default_smoothing_ratio

__all__ = ["Case", "CaseError", "load_case", "case_from_dict", "write_resolved"]


class CaseError(ValueError):
    """An invalid case file, reported as one line.

    Attributes
    ----------
    file : str
        The case file (or the ``source`` given to :func:`case_from_dict`).
    key : str or None
        Dotted path of the (first) offending key, e.g. ``"plates.t_cold"``.
    message : str
        Everything after ``"file: "`` in ``str(error)``.
    """

    def __init__(self, file: str, key: str | None, message: str):
        self.file, self.key = str(file), key
        self.message = message.replace("\r", "\\r").replace("\n", "\\n")
        super().__init__(f"{self.file}: {self.message}")


class _Invalid(ValueError):
    """Raised by cross-field checks: a list of (dotted key, full message)."""

    def __init__(self, problems: list[tuple[str, str]]):
        super().__init__("; ".join(m for _, m in problems))
        self.problems = problems


def _f(default=..., doc: str = "", unit: str | None = None, **constraints):
    """A Field whose description carries the meaning and the unit."""
    return Field(default, description=f"{doc} [{unit}]" if unit else doc,
                 json_schema_extra={"unit": unit} if unit else None, **constraints)


def _raise_if(problems):
    if problems:
        raise _Invalid(problems)


class _Section(BaseModel):
    # strict: a TOML string is never silently taken for a number or a bool
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class Cell(_Section):
    height: float = _f(1.0, "Distance H between the plates.", "m", gt=0)
    aspect_ratio: float = _f(..., "Width / height.", gt=0, le=64)
    depth_ratio: float | None = _f(None, "Depth / height, 3-D only; default aspect_ratio.", gt=0, le=64)
    sides: Literal["periodic", "walls"] = _f(..., "Lateral boundaries: periodic or adiabatic no-slip walls.")


class Resolution(_Section):
    particles_per_height: int = _f(..., "Fluid particles across the height, H / dr.", ge=8, le=2000)
    smoothing_ratio: float | None = _f(
        None, "Smoothing length over spacing, h / dr; default 2.2 in 2-D, 2.0 in 3-D (see rbcsph.setup.lattice).",
        ge=1.0, le=3.0)
    lattice: Literal["auto", "hexagonal", "square", "bcc", "cubic"] = _f(
        "auto", "Initial lattice; auto = hexagonal (2-D) or bcc (3-D).")
    wall_layers: int = _f(0, "Wall particle layers; 0 = enough to fill the kernel support.", ge=0)


class Plates(_Section):
    t_hot: float = _f(..., "Temperature of the bottom (hot) plate.", "K", gt=0)
    t_cold: float = _f(..., "Temperature of the top (cold) plate.", "K", gt=0)

    @model_validator(mode="after")
    def _ordered(self):
        _raise_if([("plates.t_hot", f"plates.t_hot: must be >= plates.t_cold (got t_hot = {self.t_hot!r} K, "
                    f"t_cold = {self.t_cold!r} K)")] if self.t_hot < self.t_cold else [])
        return self


class StiffenedGas(_Section):
    gamma: float = _f(..., "Ratio of specific heats c_p / c_V.", gt=1)
    sound_speed: float = _f(..., "Reference sound speed.", "m/s", gt=0)
    heat_capacity_v: float = _f(..., "Specific heat at constant volume c_V.", "J/(kg K)", gt=0)
    density: float = _f(..., "Reference density.", "kg/m^3", gt=0)
    pressure: float = _f(..., "Reference pressure p_0 at (density, s = 0), thesis (3.1)-(3.5).", "Pa")


class QuadraticFit(_Section):
    preset: Literal["thesis_helium"] | None = _f(None, "Built-in coefficients; default thesis_helium.")
    coefficients_file: str | None = _f(
        None, "Fit file of `rbcsph fit-eos --save` (any order; instead of preset), relative to the case file.",
        min_length=1)

    @model_validator(mode="after")
    def _one(self):
        _raise_if([("fluid.quadratic_fit.preset", "give fluid.quadratic_fit.preset or "
                    "fluid.quadratic_fit.coefficients_file, not both")]
                  if self.preset is not None and self.coefficients_file is not None else [])
        return self


class Helium(_Section):
    temperature_margin: float = _f(0.5, "How far the property table extends beyond the plates.", "K", ge=0)


class Fluid(_Section):
    eos: Literal["linear", "stiffened_gas", "quadratic_fit", "helium"] = _f(..., "Equation of state.")
    gravity: float = _f(9.81, "Gravitational acceleration (downwards).", "m/s^2", ge=0)
    pressure: float = _f(1e5, "Isobar p0 of the linear and helium EOS.", "Pa", gt=0)
    viscosity: float | None = _f(None, "Dynamic viscosity mu (with conductivity).", "Pa s", gt=0)
    conductivity: float | None = _f(None, "Thermal conductivity k (with viscosity).", "W/(m K)", gt=0)
    rayleigh: float | None = _f(None, "Rayleigh number (with prandtl; sets mu and k).", gt=0)
    prandtl: float | None = _f(None, "Prandtl number (with rayleigh).", gt=0)
    density: float = _f(1.0, "Linear law: reference density rho0.", "kg/m^3", gt=0)
    expansion: float | None = _f(None, "Linear law: thermal expansion coefficient (required).", "1/K", gt=0)
    heat_capacity: float = _f(1000.0, "Linear law: specific heat c_p.", "J/(kg K)", gt=0)
    reference_temperature: float | None = _f(None, "Linear law: T0; None = mean of the plates.", "K", gt=0)
    stiffened_gas: StiffenedGas | None = _f(None, "Stiffened-gas parameters (required iff eos = stiffened_gas).")
    quadratic_fit: QuadraticFit | None = _f(None, "Quadratic-fit source (eos = quadratic_fit only).")
    helium: Helium | None = _f(None, "CoolProp helium table (eos = helium only).")

    @model_validator(mode="after")
    def _consistent(self):
        _raise_if(_fluid_problems(self))
        return self


def _fluid_problems(f: Fluid) -> list[tuple[str, str]]:
    problems = []
    for table in ("stiffened_gas", "quadratic_fit", "helium"):
        if getattr(f, table) is not None and f.eos != table:
            problems.append((f"fluid.{table}", f"[fluid.{table}] is only allowed with eos = {table!r} "
                             f"(got eos = {f.eos!r})"))
    if f.eos == "stiffened_gas" and f.stiffened_gas is None:
        problems.append(("fluid.stiffened_gas", "eos = 'stiffened_gas' needs a [fluid.stiffened_gas] table"))
    if f.eos == "linear" and f.expansion is None:
        problems.append(("fluid.expansion", "missing required key 'fluid.expansion' (needed by eos = 'linear')"))
    given = {k for k in ("viscosity", "conductivity", "rayleigh", "prandtl") if getattr(f, k) is not None}
    either = "give fluid.viscosity and fluid.conductivity, or fluid.rayleigh and fluid.prandtl"
    if given & {"viscosity", "conductivity"} and given & {"rayleigh", "prandtl"}:
        problems.append((f"fluid.{sorted(given & {'rayleigh', 'prandtl'})[0]}", f"{either}, not both"))
    elif given in ({"viscosity"}, {"conductivity"}, {"rayleigh"}, {"prandtl"}):
        (k,) = given
        other = {"viscosity": "conductivity", "conductivity": "viscosity", "rayleigh": "prandtl",
                 "prandtl": "rayleigh"}[k]
        problems.append((f"fluid.{other}", f"missing required key 'fluid.{other}' (given with fluid.{k})"))
    elif not given and f.eos != "helium":
        problems.append(("fluid.viscosity", f"{either} (only eos = 'helium' may omit both)"))
    if given & {"rayleigh", "prandtl"} and f.eos not in ("linear", "stiffened_gas"):
        problems.append(("fluid.rayleigh", f"fluid.rayleigh/prandtl need eos = 'linear' or 'stiffened_gas' "
                         f"(got {f.eos!r}), so give fluid.viscosity and fluid.conductivity"))
    return problems


class Numerics(_Section):
    sound_speed: float | None = _f(None, "Artificial sound speed c (instead of sound_speed_factor).", "m/s", gt=0)
    sound_speed_factor: float | None = _f(
        None, "c / U_ff; default max(20, sqrt(20 / (alpha dT))) (physics.md §4 limits).", gt=1, le=10000)
    background_pressure: float | None = _f(None, "Background pressure (instead of the factor).", "Pa", ge=0)
    background_pressure_factor: float | None = _f(
        None, "Background pressure / (rho0 U_ff^2); default 0: a background pressure makes the particle fluid elastic (see rbcsph.fluids.model).", ge=0, le=1000)
    conduction: Literal["pairwise", "two_step"] = _f("pairwise", "Heat-conduction discretisation.")
    viscosity: bool = _f(True, "Physical viscosity on/off.")
    artificial_pressure: float = _f(
        0.2, "Monaghan tensile-instability epsilon (acts only where P < 0; docs/validation.md); 0 = off.", ge=0, le=1)
    artificial_pressure_exponent: int = _f(4, "Monaghan exponent n.", ge=1, le=8)
    lennard_jones: bool = _f(
        True, "Lennard-Jones repulsion on/off (with the defaults: a core of 0.5 dr against pairing and wall "
        "penetration, docs/method.md §4).")
    lennard_jones_strength: float = _f(0.0, "Lennard-Jones strength D; 0 = automatic.", "m^2/s^2", ge=0)
    lennard_jones_range: float = _f(
        0.5, "Lennard-Jones radius r0 / dr (the force acts within r0; Monaghan's wall barrier: 1).", gt=0, le=2)
    lennard_jones_wall_range: float | None = _f(
        None, "Lennard-Jones radius r0 / dr of the fluid-wall pairs; default: lennard_jones_range (a wider "
        "wall barrier with a narrow fluid core, docs/helium.md).", gt=0, le=2)
    lennard_jones_pairs: Literal["walls", "all"] = _f(
        "all", "Lennard-Jones between fluid and wall particles only, or also between fluid particles.")
    surface_barrier_range: float = _f(
        0.25, "Radius r0 / dr of the Lennard-Jones barrier on the distance to each wall surface (with "
        "numerics.lennard_jones): no particle reaches a plate or side-wall surface; 0 = off (docs/method.md §4).",
        ge=0, le=1)
    side_wall_heat: Literal["mirror", "insulating"] = _f(
        "mirror", "Adiabatic side walls conduct as mirrors of the fluid (exact zero-gradient wall), or their "
        "particles conduct nothing, which also cuts the heat carried along the wall (docs/method.md §3b).")
    cfl: float = _f(0.25, "Acoustic CFL number.", gt=0, le=1)
    viscous_number: float = _f(0.05, "Viscous time-step number (measured stability limit ~0.07).", gt=0, le=1)
    heat_number: float = _f(0.1, "Conduction time-step number (measured stability limit ~0.13).", gt=0, le=1)
    force_number: float = _f(0.25, "Force (acceleration) time-step number.", gt=0, le=1)
    dt: float | None = _f(None, "Fixed time step instead of the adaptive one.", "s", gt=0)

    @model_validator(mode="after")
    def _exclusive(self):
        _raise_if([(f"numerics.{a}", f"give numerics.{a} or numerics.{a}_factor, not both")
                   for a in ("sound_speed", "background_pressure")
                   if getattr(self, a) is not None and getattr(self, f"{a}_factor") is not None])
        return self


class Initial(_Section):
    perturbation: Literal["random", "mode", "none"] = _f("random", "Initial temperature perturbation.")
    amplitude: float = _f(1e-3, "Perturbation amplitude in units of t_hot - t_cold.", ge=0)
    wavenumber: float = _f(3.117, "Wavenumber of the 'mode' perturbation.", "1/height", gt=0)
    settle_time: float = _f(5.0, "Damped settling run before the perturbation; 0 = none.", "acoustic times L/c", ge=0, le=1000)


class Run(_Section):
    t_end: float = _f(..., "Simulated end time.", "s", gt=0)
    seed: int = _f(..., "Random seed.", ge=0)
    max_steps: int | None = _f(None, "Stop after this many steps.", ge=1)
    on_escape: Literal["fail", "warn"] = _f(
        "fail", "A fluid particle found beyond a wall surface at a diagnostics row ends the run (fail) or is "
        "recorded as a warning in summary.json (warn).")


class Output(_Section):
    directory: str = _f("runs/{name}", "Output directory; {name} is the case name.", min_length=1)
    interval: float | None = _f(None, "Time between outputs; default t_end / 20.", "s", gt=0)
    diagnostics_every: int = _f(20, "Steps between diagnostics records.", ge=1)
    checkpoint_every: int = _f(1, "Outputs between checkpoints.", ge=1)
    average_window: float = _f(0.3, "Averaging window: this fraction of t_end at the end.", gt=0, le=1)
    write_walls: bool = _f(True, "Include wall particles in the output.")


_Pixels = Annotated[int, Field(ge=64, le=8192)]


class Render(_Section):
    every: int = _f(0, "Outputs between rendered frames; 0 = off.", ge=0)
    # strict=False on the containers only: TOML arrays are lists, the items stay strict
    fields: tuple[Literal["temperature", "velocity"], ...] = _f(
        ("temperature", "velocity"), "Rendered fields.", min_length=1, strict=False)
    size: tuple[_Pixels, _Pixels] = _f((1280, 720), "Frame width and height.", "pixels", strict=False)


class Case(_Section):
    """One validated, fully resolved case (build it with :func:`load_case`)."""

    dim: int = _f(..., "Number of space dimensions, 2 or 3.", ge=2, le=3)
    name: str = _f(..., "Case name; default the file stem.", min_length=1)
    cell: Cell = _f(..., "Convection cell geometry.")
    resolution: Resolution = _f(..., "Particle resolution.")
    plates: Plates = _f(..., "Plate temperatures.")
    fluid: Fluid = _f(..., "Fluid and its equation of state.")
    numerics: Numerics = Field(default_factory=Numerics, description="Numerical parameters.")
    initial: Initial = Field(default_factory=Initial, description="Initial condition.")
    run: Run = _f(..., "Run length and seed.")
    output: Output = Field(default_factory=Output, description="Output files.")
    render: Render = Field(default_factory=Render, description="Rendered frames.")

    @model_validator(mode="after")
    def _consistent(self):
        problems, lat = [], self.resolution.lattice
        if self.dim == 2 and self.cell.depth_ratio is not None:
            problems.append(("cell.depth_ratio", "cell.depth_ratio: only allowed with dim = 3"))
        if lat != "auto" and lat not in {2: ("hexagonal", "square"), 3: ("bcc", "cubic")}[self.dim]:
            ok = "'hexagonal' or 'square'" if self.dim == 2 else "'bcc' or 'cubic'"
            problems.append(("resolution.lattice", f"resolution.lattice: {lat!r} is not a {self.dim}-D "
                             f"lattice (with dim = {self.dim} use 'auto', {ok})"))
        f, dt = self.fluid, self.plates.t_hot - self.plates.t_cold
        if f.eos == "linear" and f.expansion is not None and not f.expansion * dt <= 0.5:
            problems.append(("fluid.expansion", f"fluid.expansion: expansion * (t_hot - t_cold) must be <= 0.5 "
                             f"(got {f.expansion * dt:.4g}: the linear-law density would turn negative)"))
        _raise_if(problems)
        return self

    def to_dict(self) -> dict:
        """Plain nested dict of the case, unset optional keys left out."""
        return self.model_dump(exclude_none=True)

    def to_toml(self) -> str:
        """TOML text that :func:`load_case` reads back into an equal Case."""
        return tomli_w.dumps(self.to_dict())

    def __repr__(self) -> str:
        f, c = self.fluid, self.cell
        shape = f"{c.aspect_ratio:g}" + (f"x{c.depth_ratio:g}" if self.dim == 3 else "")
        props = (f"Ra={f.rayleigh:g}, Pr={f.prandtl:g}" if f.rayleigh is not None else
                 f"mu={f.viscosity:g}, k={f.conductivity:g}" if f.viscosity is not None else "CoolProp")
        return (f"Case({self.name!r}, {self.dim}-D, aspect {shape}, {c.sides}, "
                f"{self.resolution.particles_per_height}/H, eos={f.eos}, {props}, "
                f"T={self.plates.t_hot:g}/{self.plates.t_cold:g} K, t_end={self.run.t_end:g} s)")


# --- loading -----------------------------------------------------------------

def load_case(path, overrides: typing.Sequence[str] = ()) -> Case:
    """Read, override and validate a case file.

    Parameters
    ----------
    path : str or Path
    overrides : sequence of str
        ``"section.key=value"``; the value is a TOML literal, or else a string
        (``cell.sides=walls``). Applied in order, before validation.

    Raises
    ------
    CaseError
    """
    path, file = Path(path), str(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise CaseError(file, None, "no such file") from None
    except tomllib.TOMLDecodeError as exc:  # its message has "(at line L, column C)"
        raise CaseError(file, None, f"invalid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CaseError(file, None, f"cannot read: {exc}") from None
    return case_from_dict(data, source=file, overrides=overrides)


def case_from_dict(data: dict, source: str = "<dict>", overrides: typing.Sequence[str] = ()) -> Case:
    """Validate a case given as a nested dict (as parsed from TOML).

    ``source`` names the origin in error messages and gives the default name.
    """
    source = str(source)
    if not isinstance(data, dict):
        raise CaseError(source, None, f"a case must be a table (got {type(data).__name__})")
    data = copy.deepcopy(data)
    if isinstance(overrides, str):
        overrides = [overrides]
    for text in overrides:
        _apply_override(data, text, source)
    data.setdefault("name", "case" if source.startswith("<") else Path(source).stem)
    try:
        return _resolve(Case.model_validate(data), source)
    except ValidationError as exc:
        raise _case_error(exc, source, overrides) from None


def _resolve(case: Case, source: str = "<dict>") -> Case:
    """Fill the derived defaults (module docstring) and re-validate them."""
    d = case.to_dict()
    if case.dim == 3:
        d["cell"].setdefault("depth_ratio", case.cell.aspect_ratio)
    d["resolution"].setdefault("smoothing_ratio", default_smoothing_ratio(case.dim))
    fluid = d["fluid"]
    if case.fluid.eos in ("quadratic_fit", "helium"):
        fluid.setdefault(case.fluid.eos, {})
    if case.fluid.eos == "quadratic_fit" and "coefficients_file" not in fluid["quadratic_fit"]:
        fluid["quadratic_fit"].setdefault("preset", "thesis_helium")
    elif case.fluid.eos == "quadratic_fit" and not source.startswith("<"):
        # relative to the case file, made absolute so that case.resolved.toml (written
        # elsewhere, read back by --resume) still names the same file
        file = Path(fluid["quadratic_fit"]["coefficients_file"]).expanduser()
        fluid["quadratic_fit"]["coefficients_file"] = os.path.abspath(Path(source).parent / file)
    d["output"].setdefault("interval", case.run.t_end / 20)
    d["output"]["directory"] = case.output.directory.replace("{name}", case.name)
    return Case.model_validate(d)


def write_resolved(case: Case, directory) -> Path:
    """Write ``case.resolved.toml`` (every default filled in) into ``directory``."""
    path = Path(directory) / "case.resolved.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("# Resolved case: every default filled in; rbcsph.load_case reads it back.\n"
                    + case.to_toml(), encoding="utf-8")
    return path


# --- overrides -----------------------------------------------------------------

def _apply_override(data: dict, text: str, source: str) -> None:
    """Set one ``section.key=value`` in ``data``, checking the key against the schema."""
    key, sep, raw = str(text).partition("=")
    parts = key.strip().split(".")
    if not sep or not all(p.strip() for p in parts):
        raise CaseError(source, None, f"override {text!r}: expected section.key=value")
    parts = [p.strip() for p in parts]
    model = Case
    for i, part in enumerate(parts):
        here = ".".join(parts[: i + 1])
        if model is None:
            raise CaseError(source, here, f"override {text!r}: {'.'.join(parts[:i])!r} is not a table")
        if part not in model.model_fields:
            raise CaseError(source, here, f"override {text!r}: {_unknown(here, model)}")
        model = _model_of(model.model_fields[part].annotation)
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()  # a bare word is a string
    node = data
    for i, part in enumerate(parts[:-1]):
        if not isinstance(node.setdefault(part, {}), dict):
            raise CaseError(source, ".".join(parts[: i + 1]),
                            f"override {text!r}: '{'.'.join(parts[: i + 1])}' is not a table in the case")
        node = node[part]
    node[parts[-1]] = value


# --- turning pydantic errors into one line -------------------------------------

def _model_of(annotation):
    """The section model inside ``annotation`` (``Model`` or ``Model | None``), else None."""
    for t in (annotation, *typing.get_args(annotation)):
        if isinstance(t, type) and issubclass(t, BaseModel):
            return t
    return None


def _unknown(key: str, model) -> str:
    parent, _, name = key.rpartition(".")
    close = difflib.get_close_matches(name, list(model.model_fields), n=1)
    hint = (f"did you mean '{parent + '.' if parent else ''}{close[0]}'?" if close
            else "allowed: " + ", ".join(model.model_fields))
    return f"unknown key '{key}' ({hint})"


def _field(loc: tuple):
    """FieldInfo of the field at ``loc`` (item indices skipped), or None."""
    model, info = Case, None
    for part in (p for p in loc if not isinstance(p, int)):
        if model is None or part not in model.model_fields:
            return None
        info = model.model_fields[part]
        model = _model_of(info.annotation)
    return info


def _range(info, item: bool) -> str:
    """'must be in [a, b] unit' from the field's (or its items') constraints."""
    metas = list(info.metadata) if info is not None and not item else []
    for arg in typing.get_args(info.annotation) if info is not None and item else ():
        if typing.get_origin(arg) is Annotated:  # render.size items: Annotated[int, Field(ge=, le=)]
            metas += [m for meta in typing.get_args(arg)[1:] for m in getattr(meta, "metadata", [meta])]
    lo = next((("(", m.gt) if isinstance(m, at.Gt) else ("[", m.ge) for m in metas
               if isinstance(m, (at.Gt, at.Ge))), None)
    hi = next(((")", m.lt) if isinstance(m, at.Lt) else ("]", m.le) for m in metas
               if isinstance(m, (at.Lt, at.Le))), None)
    unit = (info.json_schema_extra or {}).get("unit") if info is not None else None
    unit = f" {unit}" if unit else ""
    if lo and hi:
        return f"must be in {lo[0]}{lo[1]:g}, {hi[1]:g}{hi[0]}{unit}"
    if lo or hi:
        op = {"(": ">", "[": ">=", ")": "<", "]": "<="}[(lo or hi)[0]]
        return f"must be {op} {(lo or hi)[1]:g}{unit}"
    return "is out of range"


_TYPES = {"float_type": "must be a number", "int_type": "must be an integer", "bool_type": "must be true or false",
          "string_type": "must be a string", "finite_number": "must be a finite number",
          "model_type": "must be a table", "tuple_type": "must be an array", "string_too_short": "must not be empty"}
_BOUNDS = ("greater_than", "greater_than_equal", "less_than", "less_than_equal")


def _show(value) -> str:
    text = "a table" if isinstance(value, dict) else repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _describe(err: dict) -> list[tuple[str, str]]:
    """[(dotted key, 'key: what is wrong (got value)')] for one pydantic error."""
    loc, kind, ctx, value = err["loc"], err["type"], err.get("ctx", {}), err.get("input")
    if isinstance(ctx.get("error"), _Invalid):
        return list(ctx["error"].problems)
    if kind == "missing" and loc and isinstance(loc[-1], int):  # a too short fixed-length array
        loc, kind, ctx = loc[:-1], "too_short", {"min_length": len(typing.get_args(_field(loc).annotation))}
    key = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in loc).lstrip(".")
    info = _field(loc)
    if kind == "extra_forbidden":
        parent = _field(loc[:-1])
        return [(key, _unknown(key, _model_of(parent.annotation) if parent else Case))]
    if kind == "missing":
        table = info is not None and _model_of(info.annotation)
        return [(key, f"missing required table [{key}]" if table else f"missing required key '{key}'")]
    if kind in _BOUNDS:
        text = _range(info, isinstance(loc[-1], int))
    elif kind == "literal_error":
        literal = next((t for t in (info.annotation, *typing.get_args(info.annotation))
                        if typing.get_origin(t) is Literal), None) if info else None
        close = difflib.get_close_matches(value, typing.get_args(literal), n=1) if isinstance(value, str) else []
        text = f"must be {ctx['expected']}" + (f" (got {value!r}, did you mean {close[0]!r}?)" if close else "")
    elif kind in ("too_short", "too_long"):
        text = (f"must have at least {ctx['min_length']} item(s)" if kind == "too_short"
                else f"must have at most {ctx['max_length']} items")
    else:
        text = _TYPES.get(kind, err["msg"][:1].lower() + err["msg"][1:])
    return [(key, f"{key}: {text}" + ("" if "(got" in text or value is None else f" (got {_show(value)})"))]


def _case_error(exc: ValidationError, source: str, overrides) -> CaseError:
    """One CaseError for all of a ValidationError (unknown keys first, at most 5)."""
    errors = sorted(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")
    # an array with a bad item also fails its length check: report the item only
    errors = [e for e in errors if e["type"] not in ("too_short", "too_long")
              or not any(len(o["loc"]) > len(e["loc"]) and o["loc"][: len(e["loc"])] == e["loc"] for o in errors)]
    items = [item for err in errors for item in _describe(err)]
    texts = []
    for key, text in items:
        hit = [o for o in overrides if (k := str(o).partition("=")[0].strip()) == key
               or key.startswith((k + ".", k + "["))]
        texts.append(f"override {hit[-1]!r}: {text}" if hit else text)
    more = f"; ... and {len(texts) - 5} more" if len(texts) > 5 else ""
    return CaseError(source, items[0][0] if items else None, "; ".join(texts[:5]) + more)
