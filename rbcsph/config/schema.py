"""The case schema: every key of a case file, with its meaning, unit, range and default.

Each section is a frozen, strict pydantic model; :class:`Case` holds them all.
This is the one place where rbcsph's defaults live (:mod:`rbcsph.config.case`
reads and resolves a file against it). Importable without Taichi.
"""

from __future__ import annotations

from typing import Annotated, Literal

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, model_validator

from rbcsph.setup.lattice import LATTICES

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
        None, "c / U_ff; default max(20, sqrt(20 / (alpha dT))) (docs/physics.md §4.4).", gt=1, le=10000)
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
    particle_shifting: float = _f(
        2.0, "Particle shifting coefficient A: at the end of each step a fluid particle also moves by -A h |v| dt "
        "grad C, down its concentration gradient, against the particle noise of a shear flow (docs/method.md §4); "
        "0 = off.", ge=0, le=10)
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
    steady_window: float | None = _f(
        None, "End the run once it is steady: the first- and second-half means of the Nusselt estimators and "
        "of Re over the last steady_window agree within steady_tolerance (t_end is then the longest run).",
        "s", gt=0)
    steady_tolerance: float = _f(0.02, "Relative difference of the halves' means that counts as steady.",
                                 gt=0, le=0.2)

    @model_validator(mode="after")
    def _window_fits(self):
        if self.steady_window is not None and not self.steady_window < self.t_end:
            _raise_if([("run.steady_window", f"run.steady_window must be shorter than run.t_end "
                        f"(got {self.steady_window:g} s >= {self.t_end:g} s)")])
        return self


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
        if lat != "auto" and lat not in LATTICES[self.dim]:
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
