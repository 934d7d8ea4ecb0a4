"""The grid of a sweep: members from ``--vary KEY=V1,V2`` lists or a ``[sweep]`` table, all
checked against the case schema before anything starts.

A member's overrides are the fixed ``--set`` ones followed by its varied values, in the order
the keys were given; its folder is ``OUT/key=value,key=value`` of the varied keys. Every
problem is a :class:`SweepError` or the loader's ``CaseError``: one line naming the key and
the value, exit 2 (rbcsph/cli.py).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import re
import tomllib
from pathlib import Path

from rbcsph.config.case import CaseError, load_case
from rbcsph.sweep.member import Member

#: Keys of a ``[sweep]`` table; the run options mirror the command's (rbcsph/sweep/command.py).
TABLE_KEYS = ("case", "vary", "set", "zip", "out", "workers", "threads_per_run", "scheduler", "reference",
              "retry_failed", "kernel_cache")
_UNSAFE = re.compile(r"[^A-Za-z0-9._+\-=\[\]]")


class SweepError(ValueError):
    """A bad sweep definition (reported as one line, exit code 2)."""


@dataclasses.dataclass(frozen=True)
class Value:
    """One value of a varied key: the TOML literal given to ``--set`` and its label in names."""

    literal: str
    label: str


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A case, its fixed overrides and the varied keys with their values."""

    case: Path
    fixed: tuple[str, ...]
    vary: tuple[tuple[str, tuple[Value, ...]], ...]
    zip: bool
    out: Path

    @property
    def keys(self) -> list[str]:
        return [key for key, _ in self.vary]

    def members(self) -> list[Member]:
        """The Cartesian product (or, zipped, the i-th values together) of the varied values."""
        lists = [[(key, value) for value in values] for key, values in self.vary]
        combos = zip(*lists) if self.zip else itertools.product(*lists)
        members = []
        for combo in combos:
            name = ",".join(f"{key}={_UNSAFE.sub('_', value.label)}" for key, value in combo) or "base"
            overrides = (*self.fixed, *(f"{key}={value.literal}" for key, value in combo))
            members.append(Member(name, str(self.case), overrides, str(self.out / name),
                                  tuple((key, value.label) for key, value in combo)))
        return members

    def definition(self) -> dict:
        """What the state file and sweep.json record of the sweep."""
        return {"case": str(self.case), "fixed": list(self.fixed), "zip": self.zip,
                "vary": {key: [v.label for v in values] for key, values in self.vary}}


def split_values(text: str) -> list[str]:
    """``"1e4,[1,2],'a,b'"`` -> ``["1e4", "[1,2]", "'a,b'"]``: commas inside brackets or quotes stay."""
    items, depth, quote, start = [], 0, None, 0
    for i, char in enumerate(text):
        if quote:
            quote = None if char == quote else quote
        elif char in "\"'":
            quote = char
        elif char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        elif char == "," and depth == 0:
            items.append(text[start:i].strip())
            start = i + 1
    items.append(text[start:].strip())
    return items


def parse_vary(text: str) -> tuple[str, tuple[Value, ...]]:
    """``--vary KEY=V1,V2,...`` as a key and its values (the texts as typed)."""
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise SweepError(f"--vary {text!r}: expected KEY=VALUE1,VALUE2,...")
    items = split_values(values) if values.strip() else []
    if not items:
        raise SweepError(f"--vary {key}: empty list of values")
    if "" in items:
        raise SweepError(f"--vary {key}={values}: an empty value in the list")
    return key, tuple(Value(item, item.strip("\"'")) for item in items)


def _literal(value) -> str:
    """A TOML literal of a value read from a [sweep] table (validation/common.py's form)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, dict)):
        import tomli_w

        return tomli_w.dumps({"v": value}).partition("=")[2].strip()
    return repr(value)


def table_vary(source: str, table) -> list[tuple[str, tuple[Value, ...]]]:
    """``[sweep.vary]``: each key a non-empty list of values."""
    if not isinstance(table, dict):
        raise SweepError(f"{source}: sweep.vary must be a table of lists")
    found = []
    for key, values in table.items():
        if not isinstance(values, list):
            raise SweepError(f"{source}: sweep.vary.\"{key}\" must be a list of values (got {values!r})")
        if not values:
            raise SweepError(f"{source}: sweep.vary.\"{key}\": empty list of values")
        found.append((key, tuple(Value(_literal(v), v if isinstance(v, str) else _literal(v)) for v in values)))
    return found


def table_set(source: str, value) -> list[str]:
    """``sweep.set``: a list of ``"key=value"`` strings or a table of key = value."""
    if isinstance(value, dict):
        return [f"{key}={_literal(v)}" for key, v in value.items()]
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        return list(value)
    raise SweepError(f"{source}: sweep.set must be a list of \"key=value\" strings or a table")


def read_table(path: Path) -> dict | None:
    """The ``[sweep]`` table of ``path`` with its paths made absolute, or None if ``path`` is a case."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SweepError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise SweepError(f"{path}: cannot read: {exc}") from None
    if "sweep" not in data:
        return None
    table, others = data["sweep"], sorted(set(data) - {"sweep"})
    if others:
        raise SweepError(f"{path}: a sweep file holds only the [sweep] table (found {', '.join(others)}); "
                         f"the case goes in sweep.case")
    unknown = sorted(set(table) - set(TABLE_KEYS))
    if unknown:
        raise SweepError(f"{path}: unknown key 'sweep.{unknown[0]}' (allowed: {', '.join(TABLE_KEYS)})")
    if "case" not in table:
        raise SweepError(f"{path}: missing required key 'sweep.case' (the case file, relative to this file)")
    for key in ("case", "reference"):  # relative to the sweep file
        if key in table:
            table[key] = str((path.parent / table[key]).resolve())
    return table


def validate(sweep: Sweep, members: list[Member]) -> None:
    """Every varied value on its own, then every member, against the case schema."""
    seen = set()
    for key, values in sweep.vary:
        if key in seen:
            raise SweepError(f"--vary {key}: the key is varied twice")
        seen.add(key)
        if any(o.partition("=")[0].strip() == key for o in sweep.fixed):
            raise SweepError(f"--vary {key}: the key is also fixed by --set")
        labels = [v.label for v in values]
        if len(set(labels)) != len(labels):
            raise SweepError(f"--vary {key}: a value is listed twice ({', '.join(labels)})")
    if sweep.zip and len({len(values) for _, values in sweep.vary}) > 1:
        lengths = ", ".join(f"{key}: {len(values)}" for key, values in sweep.vary)
        raise SweepError(f"--zip needs lists of one length ({lengths})")
    load_case(sweep.case, sweep.fixed)  # the fixed overrides alone: a CaseError names the key
    for key, values in sweep.vary:
        for value in values:
            load_case(sweep.case, [*sweep.fixed, f"{key}={value.literal}"])
    names = [m.name for m in members]
    if len(set(names)) != len(names):
        raise SweepError("two members would share a folder name: make the values distinct")
    for member in members:
        try:
            load_case(sweep.case, member.overrides)
        except CaseError as exc:  # a combination that no value alone breaks
            raise SweepError(f"member {member.name}: {exc}") from None
