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
:func:`rbcsph.fluids.model.build_fluid` from the docs/physics.md §4.4 limits). A minimal case::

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
import os
import tomllib
import typing
from pathlib import Path

from pydantic import ValidationError

from rbcsph.config.errors import CaseError, _case_error, _model_of, _unknown
from rbcsph.config.schema import (Case, Cell, Fluid, Helium, Initial, Numerics, Output, Plates, QuadraticFit,
                                  Render, Resolution, Run, StiffenedGas)
from rbcsph.setup.lattice import default_smoothing_ratio

__all__ = ["Case", "CaseError", "load_case", "case_from_dict", "physics_keys", "resolved_toml", "write_resolved", "Cell", "Fluid",
           "Helium", "Initial", "Numerics", "Output", "Plates", "QuadraticFit", "Render", "Resolution", "Run",
           "StiffenedGas"]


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
        if path.exists() and not path.is_file():
            raise CaseError(file, None, "not a case file (a folder or a device, not a regular file)")
        with path.open("rb") as fh:
            raw = fh.read(MAX_CASE_BYTES + 1)
        if len(raw) > MAX_CASE_BYTES:
            raise CaseError(file, None, f"larger than {MAX_CASE_BYTES // 1024} KiB: not a case file")
        data = tomllib.loads(raw.decode("utf-8"))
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


#: Largest case file read [bytes]: a case is a page of TOML.
MAX_CASE_BYTES = 1 << 20

#: Keys that say how long a run goes on: a run continued with new values of these (a longer
#: t_end, a steady criterion) is the same run, extended (rbcsph/sweep/member.py: plan).
RUN_LENGTH_KEYS = ("run.t_end", "run.max_steps", "run.steady_window", "run.steady_tolerance")
#: Keys that change what a run writes, or how long it runs, but not what it computes.
OUTPUT_KEYS = ("name", "output", "render", "run.on_escape", *RUN_LENGTH_KEYS)


def physics_keys(case: Case) -> dict:
    """The keys that set what a case computes, flattened to dotted names (a checkpoint's
    fingerprint: a resumed run must continue the same physics)."""
    return {name: list(value) if isinstance(value, tuple) else value for name, value in flat_keys(case).items()
            if not any(name == key or name.startswith(f"{key}.") for key in OUTPUT_KEYS)}


def flat_keys(case: Case) -> dict:
    """Every set key of the case under its dotted name."""
    flat = {}

    def walk(node, prefix):
        for key, value in node.items():
            if isinstance(value, dict):
                walk(value, f"{prefix}{key}.")
            else:
                flat[f"{prefix}{key}"] = value

    walk(case.to_dict(), "")
    return flat


def run_length_changes(old: Case, new: Case) -> dict | None:
    """``{dotted key: new value}`` when ``new`` is ``old`` with other RUN_LENGTH_KEYS values
    (each set in ``new``: an override cannot unset a key); None when anything else differs."""
    before, after = flat_keys(old), flat_keys(new)
    changed = {k for k in before.keys() | after.keys() if before.get(k) != after.get(k)}
    if not changed <= set(RUN_LENGTH_KEYS) or not changed <= after.keys():
        return None
    return {key: after[key] for key in sorted(changed)}


def resolved_toml(case: Case) -> str:
    """The text of ``case.resolved.toml``: the case with every default filled in."""
    return "# Resolved case: every default filled in; rbcsph.load_case reads it back.\n" + case.to_toml()


def write_resolved(case: Case, directory) -> Path:
    """Write ``case.resolved.toml`` (every default filled in) into ``directory``."""
    path = Path(directory) / "case.resolved.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(resolved_toml(case), encoding="utf-8")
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
