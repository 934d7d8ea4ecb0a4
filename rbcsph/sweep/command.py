"""``rbcsph sweep``: the subcommand's arguments and its run (docs/sweeps.md).

    rbcsph sweep CASE.toml --vary KEY=V1,V2,... [--vary ...] [--zip] [--set KEY=VALUE ...]
                 [--out DIR] [--workers N] [--threads-per-run T] [--scheduler ADDRESS]
                 [--retry-failed] [--reference REF.csv] [--kernel-cache DIR] [--dry-run]
    rbcsph sweep SWEEP.toml [the same options, which win over the file's]

Only argparse is imported with the CLI; the grid, Dask and Taichi come when a sweep runs.
Exit codes: 0 every member completed, 1 a member failed, 2 a bad sweep (before anything
starts), 130 / 143 stopped by SIGINT / SIGTERM (every member's folder resumable).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def _positive(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer (got {text!r})")
    return int(text)


def add_sweep_parser(commands) -> argparse.ArgumentParser:
    """The ``sweep`` subcommand on the CLI's subparsers (rbcsph/cli.py)."""
    p = commands.add_parser("sweep", help="run a grid of cases on a local or remote Dask cluster")
    p.add_argument("source", metavar="CASE_OR_SWEEP.toml", help="a case, or a file with a [sweep] table")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a case key and its values (repeatable: the Cartesian product)")
    p.add_argument("--zip", action="store_true", default=None, help="vary the keys together, not as a product")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a fixed override (repeatable)")
    p.add_argument("--out", metavar="DIR", help="the sweep folder (default: runs/sweep_<file name>)")
    p.add_argument("--workers", type=_positive, metavar="N", help="members at once (default: cores / threads)")
    p.add_argument("--threads-per-run", type=_positive, metavar="T", help="Taichi threads per member (default 1)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster, e.g. tcp://host:8786")
    p.add_argument("--retry-failed", action="store_true", default=None, help="rerun failed members from the start")
    p.add_argument("--reference", metavar="REF.csv", help="reference Nu to draw beside the sweep's")
    p.add_argument("--kernel-cache", metavar="DIR", help="Taichi kernel cache of the members on each machine")
    p.add_argument("--dry-run", action="store_true", help="check the sweep, list its members and stop")
    return p


def _option(table: dict, source, key: str, kind, given):
    """A run option: the command line's, else the [sweep] table's (type-checked), else None."""
    if given is not None:
        return given
    value = table.get(key)
    if value is None:
        return None
    from rbcsph.sweep.spec import SweepError

    ok = isinstance(value, kind) and not (kind is int and (isinstance(value, bool) or value < 1))
    if not ok:
        raise SweepError(f"{source}: sweep.{key} must be {'a positive integer' if kind is int else kind.__name__} "
                         f"(got {value!r})")
    return value


def build(args):
    """(Sweep, run options) from the command line and the source file's [sweep] table."""
    from rbcsph.sweep import spec

    source = Path(args.source)
    table = spec.read_table(source) if source.is_file() else None
    case = Path(table["case"]) if table else source
    table = table or {}
    vary = dict(spec.table_vary(source, table.get("vary", {})))
    vary.update(spec.parse_vary(text) for text in args.vary)
    if not vary:
        raise spec.SweepError("nothing to vary: give --vary KEY=VALUE1,VALUE2,... (or a [sweep.vary] table)")
    fixed = [*(spec.table_set(source, table["set"]) if "set" in table else []), *args.set]
    out = Path(_option(table, source, "out", str, args.out) or f"runs/sweep_{source.stem}")
    sweep = spec.Sweep(case.resolve(), tuple(fixed), tuple(vary.items()),
                       bool(_option(table, source, "zip", bool, args.zip)), out.resolve())
    options = {"workers": _option(table, source, "workers", int, args.workers),
               "threads": _option(table, source, "threads_per_run", int, args.threads_per_run) or 1,
               "scheduler": _option(table, source, "scheduler", str, args.scheduler),
               "retry_failed": bool(_option(table, source, "retry_failed", bool, args.retry_failed)),
               "reference": _option(table, source, "reference", str, args.reference),
               "kernel_cache": _option(table, source, "kernel_cache", str, args.kernel_cache)}
    return sweep, options


def _prepare(args):
    """Everything checked before anything starts: (sweep, options, members, state, reference)."""
    from rbcsph.sweep import spec
    from rbcsph.sweep.plots import read_reference
    from rbcsph.sweep.state import SweepState

    sweep, options = build(args)
    members = sweep.members()
    spec.validate(sweep, members)
    reference = read_reference(options["reference"]) if options["reference"] else None
    if args.dry_run:
        return sweep, options, members, None, reference
    try:
        sweep.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise spec.SweepError(f"{sweep.out}: cannot create the sweep folder ({exc.strerror or exc})") from None
    state = SweepState.open(sweep.out, sweep.definition(), members)
    state.save()
    return sweep, options, members, state, reference


def _finish(sweep, state, names, reference, outcome, seconds: float) -> None:
    """The tables, the plot and the closing lines."""
    from rbcsph.sweep.plots import nusselt_plot
    from rbcsph.sweep.table import counts, write_tables

    rows = state.rows(names)
    paths = list(write_tables(sweep.out, sweep.definition(), rows))
    try:
        figure = nusselt_plot(sweep.out, rows, sweep.keys, f"{sweep.case.stem}: {len(names)} members", reference)
    except Exception as exc:  # noqa: BLE001 - the tables matter more than the figure
        print(f"rbcsph: sweep: no plot ({type(exc).__name__}: {exc})", file=sys.stderr)
        figure = None
    c = counts(row["status"] for row in rows)
    print(f"sweep: {c['completed']} completed, {c['failed']} failed, {c['interrupted'] + c['pending']} not finished "
          f"(of {len(names)}) in {seconds:.3g} s")
    if outcome.signal is not None:
        print("sweep interrupted: the same command resumes it", file=sys.stderr)
    for path in [*paths, figure]:
        if path is not None:
            print(path)


def run_sweep_command(args) -> int:
    """``rbcsph sweep``: returns the exit code (module docstring)."""
    from rbcsph.config.case import CaseError
    from rbcsph.sweep.spec import SweepError

    try:
        sweep, options, members, state, reference = _prepare(args)
    except (SweepError, CaseError) as exc:
        print(f"rbcsph: error: {exc}", file=sys.stderr)
        return 2
    if args.dry_run:
        for member in members:
            print(f"{member.out}: {' '.join(member.overrides)}")
        return 0
    from rbcsph.sweep.engine import EngineOptions, run_members
    from rbcsph.sweep.progress import Display

    names = [m.name for m in members]
    display, finished = Display(state, names), set()

    def on_start(name, info):
        if name not in finished:  # a start event can arrive after its result
            state.mark_running(name, info)
            state.save()
            display.started(name, info)

    def on_finish(name, row):
        from rbcsph.sweep.table import write_tables

        finished.add(name)
        state.record(name, row)
        state.save()
        write_tables(sweep.out, sweep.definition(), state.rows(names))
        display.finished(name, row)

    engine = EngineOptions(threads=options["threads"], workers=options["workers"], scheduler=options["scheduler"],
                           retry_failed=options["retry_failed"], kernel_cache=options["kernel_cache"])
    started = time.perf_counter()
    try:
        outcome = run_members(members, engine, on_start, on_finish, say=lambda text: print(text, file=sys.stderr))
    except SweepError as exc:
        print(f"rbcsph: error: {exc}", file=sys.stderr)
        return 2
    _finish(sweep, state, names, reference, outcome, time.perf_counter() - started)
    return outcome.exit_code
