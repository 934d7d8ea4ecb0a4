"""Case-file errors: :class:`CaseError`, and pydantic's validation errors turned into one line
that names the file, the dotted key and the allowed range."""

from __future__ import annotations

import difflib
import typing
from typing import Annotated, Literal

import annotated_types as at
from pydantic import BaseModel, ValidationError

from rbcsph.config.schema import Case, _Invalid
from rbcsph.errors import UserError


class CaseError(UserError, ValueError):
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
