"""Command line: ``python -m rbcsph``.

    python -m rbcsph CASE.toml [--out DIR] [--set KEY=VALUE ...] [--max-steps N]
    python -m rbcsph --resume DIR [--max-steps N]
    python -m rbcsph info CASE.toml [--json]
    python -m rbcsph render OUT_DIR [--field both] [--every K] [--size WxH] [--movie FILE]
    python -m rbcsph plot OUT_DIR
    python -m rbcsph fit-eos [--fluid Helium] [--temperature 5.0] [--pressure 1e5] [--order 2|3]
                             [--samples 100] [--window-temperature 0.01] [--window-pressure 0.05]
                             [--seed S] [--save FILE.toml] [--json]

Exit codes: 0 success, 1 failed run, 2 user error (one ``rbcsph: error:``
line, no traceback), 130 / 143 interrupted by SIGINT / SIGTERM (a checkpoint
is written first, so that ``--resume`` continues the run).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import math
import os
import signal
import sys
import time
from pathlib import Path

from rbcsph import __version__
from rbcsph.config.case import CaseError, load_case
from rbcsph.console import EXIT_SIGNAL, Progress, Signals, duration
from rbcsph.errors import UserError
from rbcsph.output.files import plain
from rbcsph.sweep.command import add_sweep_parser, run_sweep_command  # argparse only: Dask comes with a sweep

# rbcsph.fluids.model imports Taichi (whose banner goes to stdout): it is imported
# only once a case loaded, and its FluidError is looked up in _fluid_error.

log = logging.getLogger("rbcsph")

COMMANDS = ("run", "resume", "info", "render", "plot", "fit-eos", "sweep")


def _fluid_error(exc: BaseException) -> bool:
    fluids = sys.modules.get("rbcsph.fluids.model")  # not imported: exc cannot be one
    return fluids is not None and isinstance(exc, fluids.FluidError)


# -- arguments ---------------------------------------------------------------------------
#: Frame sizes [pixels] that `render --size` accepts: the range of the case's render.size.
PIXELS = (64, 8192)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors: the reason and where to find help."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see: {self.prog} --help)\n")


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, e.g. 1280x720 (got {text!r})") from None
    low, high = PIXELS
    if not (low <= width <= high and low <= height <= high):
        raise argparse.ArgumentTypeError(f"width and height must be in [{low}, {high}] pixels (got {text!r})")
    return width, height


def _gibibytes(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number of GiB (got {text!r})")
    return value * 2**30


def _positive(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer (got {text!r})")
    return int(text)


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="rbcsph", description="Rayleigh-Benard convection with entropic SPH.")
    parser.add_argument("--version", action="version", version=f"rbcsph {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="{" + ",".join(COMMANDS) + "}")
    engine = argparse.ArgumentParser(add_help=False)
    engine.add_argument("--threads", type=_positive, metavar="N", help="CPU threads (default: Taichi's choice)")
    engine.add_argument("--arch", choices=("cpu", "cuda", "vulkan"), default="cpu")
    engine.add_argument("--precision", choices=("f64", "f32"), default="f64")
    overrides = argparse.ArgumentParser(add_help=False)
    overrides.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                           help="override a case key, e.g. --set run.t_end=10 (repeatable)")
    running = argparse.ArgumentParser(add_help=False, parents=[engine, overrides])
    running.add_argument("--max-steps", type=_positive, metavar="N", help="stop at step N (total, also on resume)")
    running.add_argument("--no-progress", action="store_true", help="compact lines instead of a progress bar")
    running.add_argument("--max-memory", type=_gibibytes, metavar="GiB",
                         help="refuse a run that needs more memory (default: what the machine has available)")
    running.add_argument("--force", action="store_true", help="run even if the step count is absurd (> 1e9)")

    run = commands.add_parser("run", parents=[running], help="run a case (also: rbcsph CASE.toml)")
    run.add_argument("case", help="case file (.toml)")
    run.add_argument("--out", metavar="DIR", help="output folder (default: the case's output.directory)")
    run.add_argument("--overwrite", action="store_true", help="replace the run already in the output folder")
    resume = commands.add_parser("resume", parents=[running],
                                 help="continue a run from its checkpoint (also: rbcsph --resume DIR)")
    resume.add_argument("directory", nargs="?", metavar="DIR", help="the run's output folder")
    resume.add_argument("--resume", metavar="DIR", help="the same, as an option")
    info = commands.add_parser("info", parents=[engine, overrides], help="set up a case and print its numbers")
    info.add_argument("case")
    info.add_argument("--json", action="store_true", help="print JSON instead of a table")
    render = commands.add_parser("render", help="render frames (and a movie) of a run")
    render.add_argument("out_dir")
    render.add_argument("--field", choices=("temperature", "velocity", "both"), default="both")
    render.add_argument("--every", type=_positive, default=1, metavar="K", help="every K-th output")
    render.add_argument("--size", type=_size, default=(1280, 720), metavar="WxH")
    render.add_argument("--movie", metavar="FILE")
    plot = commands.add_parser("plot", help="plot the diagnostics of a run")
    plot.add_argument("out_dir")
    fit = commands.add_parser("fit-eos", help="fit e(rho, s) to CoolProp states (thesis Tables 3.2, 3.3)")
    fit.add_argument("--fluid", default="Helium", help="CoolProp fluid name (default Helium)")
    fit.add_argument("--temperature", type=float, default=5.0, metavar="K", help="reference T (default 5 K)")
    fit.add_argument("--pressure", type=float, default=1e5, metavar="PA", help="reference p (default 1e5 Pa)")
    fit.add_argument("--order", type=int, default=2, metavar="N", help="polynomial order: 2 (thesis), 3, up to 5")
    fit.add_argument("--samples", type=int, default=100, metavar="N", help="fit states (default 100)")
    fit.add_argument("--window-temperature", type=float, default=0.01, metavar="F",
                     help="relative half-width of the T window (default 0.01: T +- 1 %%)")
    fit.add_argument("--window-pressure", type=float, default=0.05, metavar="F",
                     help="relative half-width of the p window (default 0.05: p +- 5 %%)")
    fit.add_argument("--seed", type=int, default=0, help="random seed of the samples (default 0)")
    fit.add_argument("--save", metavar="FILE.toml", help="write the fit as a case coefficient file")
    fit.add_argument("--json", action="store_true", help="print JSON instead of tables")
    add_sweep_parser(commands)
    return parser


def _normalise(argv: list[str]) -> list[str]:
    """The bare forms ``CASE.toml ...`` and ``--resume DIR ...`` as subcommands."""
    if not argv or argv[0] in COMMANDS or argv[0] in ("-h", "--help", "--version"):
        return argv
    if any(a == "--resume" or a.startswith("--resume=") for a in argv):
        return ["resume", *argv]
    first = argv[0]
    if first.startswith("-") or first.endswith(".toml") or "/" in first or "." in first or Path(first).exists():
        return ["run", *argv]  # a case file, whatever its name (load_case says if it is not one)
    return argv  # argparse reports the invalid command


# -- helpers ------------------------------------------------------------------------------
def _init_taichi(args) -> None:
    """Import and start Taichi, keeping stdout for results (``info --json | jq``).

    Taichi prints a banner to stdout on import and on ti.init. The import one is
    switched off (the version is in summary.json); ti.init's goes to stderr.
    Redirecting sys.stdout during the import instead would make Taichi wrap
    every kernel call in a print-buffer flush (taichi/lang/shell.py).
    """
    os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
    from rbcsph.config.runtime import init_taichi

    with contextlib.redirect_stdout(sys.stderr):
        init_taichi(args.arch, args.precision, args.threads)


def _overrides(args) -> list[str]:
    extra = [f"run.max_steps={args.max_steps}"] if getattr(args, "max_steps", None) is not None else []
    return [*args.set, *extra]


# -- commands -------------------------------------------------------------------------------
def _simulation(args, resume: bool, held: contextlib.ExitStack):
    """The run to start or continue, its folder locked in ``held``; a bad case, override or
    output folder fails before Taichi starts."""
    from rbcsph.output.files import CHECKPOINT
    from rbcsph.run.directory import RunLock, check_output, clear, remove_temporaries

    overrides = _overrides(args)
    if resume:
        directory = Path(args.resume)
        if not (directory / CHECKPOINT).is_file():
            raise UserError(f"{directory}: no {CHECKPOINT} to resume from")
        load_case(directory / "case.resolved.toml", overrides)
        held.enter_context(RunLock(directory))
        remove_temporaries(directory)
        _init_taichi(args)
        from rbcsph.build import resume_simulation

        sim = resume_simulation(directory, overrides, _limits(args))
        print(f"resuming {directory} at step {sim.solver.step_count}, t = {sim.solver.time:.6g} s")
        return sim
    case = load_case(args.case, overrides)
    out = check_output(args.out if args.out is not None else case.output.directory, overwrite=args.overwrite)
    held.enter_context(RunLock(out))
    if args.overwrite:
        clear(out)
    _init_taichi(args)
    from rbcsph.build import build_simulation

    return build_simulation(case, output=out, limits=_limits(args))


def _limits(args):
    from rbcsph.build.preflight import Limits

    return Limits(max_memory=args.max_memory, force=args.force)


def _interrupted_in_set_up(args, resume: bool, received) -> int:
    """The one line for a signal during set-up, and its exit code."""
    from rbcsph.output.files import CHECKPOINT

    directory = Path(args.resume) if resume else None
    after = (f"the run can go on with: python -m rbcsph --resume {directory}"
             if directory is not None and (directory / CHECKPOINT).is_file() else "nothing to resume")  # fmt: skip
    print(f"rbcsph: interrupted ({received.name}) during set-up; {after}", file=sys.stderr)
    return EXIT_SIGNAL[received]


def _run(args, resume: bool) -> int:
    with Signals() as signals, contextlib.ExitStack() as held:
        try:
            sim = _simulation(args, resume, held)
        except Exception:  # noqa: BLE001 - Taichi may wrap the interruption (while compiling)
            if signals.received is None:
                raise
            return _interrupted_in_set_up(args, resume, signals.received)
        signals.immediate = False
        return _run_loop(args, sim, signals)


def _at_most(info: dict) -> str:
    """A run that ends once it is steady runs to t_end at most."""
    return "at most " if info.get("steady_window") is not None else ""


def _run_loop(args, sim, signals) -> int:
    info = sim.info()
    for text in info["warnings"]:
        print(f"warning: {text}", file=sys.stderr)
    print(f"{info['case']}: {info['particles']} particles, Ra = {info['rayleigh']:.4g}, Pr = {info['prandtl']:.4g}, "
          f"dt = {info['dt']:.3g} s ({info['dt_constraint']}), up to {info['steps']} steps, outputs in {sim.output}")
    print(f"predicted wall time {_at_most(info)}{duration(info['predicted_wall_seconds'])} "
          f"({info['measured_seconds_per_step'] * 1e3:.3g} ms per step, measured on this machine now)")
    start_step = sim.solver.step_count
    progress = Progress(sim, bar=not args.no_progress and sys.stderr.isatty())
    started = time.perf_counter()
    try:
        summary = sim.run(progress=progress, stop=lambda: signals.received is not None)
    except KeyboardInterrupt:  # a second signal: no checkpoint of this state
        progress.close()
        print(f"rbcsph: aborted at t = {sim.solver.time:.6g} s; the last checkpoint is in {sim.output}",
              file=sys.stderr)
        return EXIT_SIGNAL[signals.received or signal.SIGINT]
    except UserError:  # a damaged file found on the way: one line, exit 2
        progress.close()
        raise
    except Exception as exc:
        progress.close()
        log.debug("run failed", exc_info=True)
        # Simulation.run wrote summary.json (status, reason, failure frame) and kept
        # the last good checkpoint.
        print(f"rbcsph: run failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        print(f"rbcsph: outputs up to the failure are in {sim.output}", file=sys.stderr)
        return 1
    progress.close()
    if summary["status"] == "interrupted":
        print(f"interrupted at t = {summary['time']:.6g} s (step {summary['steps']}), "
              f"resume with: python -m rbcsph --resume {sim.output}", file=sys.stderr)
        return EXIT_SIGNAL[signals.received]
    _report(summary, summary["steps"] - start_step, time.perf_counter() - started, progress.last)
    print(f"outputs in {sim.output}")
    return 0


def _report(summary: dict, steps: int, wall: float, last: dict | None) -> None:
    """The end of a completed run: speed and the mean Nusselt numbers (or the last row's)."""
    rate = steps * summary["particles"] / wall if wall > 0 else math.nan
    steady = " (steady)" if summary.get("ended_by") == "steady" else ""
    print(f"{summary['status']}{steady}: step {summary['steps']}, t = {summary['time']:.6g} / {summary['t_end']:g} s, "
          f"{steps} steps in {duration(wall)} ({rate:.3g} particle-steps/s)")
    if summary.get("nusselt_bottom_mean") is not None:
        print(f"mean Nu (t >= {summary['average_window_start']:.4g} s): bottom {summary['nusselt_bottom_mean']:.4f}, "
              f"top {summary['nusselt_top_mean']:.4f}, volume {summary['nusselt_volume_mean']:.4f}")
    elif last is not None:
        print(f"Nu at t = {last['time']:.4g} s (averaging window not reached): bottom {last['nusselt_bottom']:.4f}, "
              f"top {last['nusselt_top']:.4f}, volume {last['nusselt_volume']:.4f}")


def _info(args) -> int:
    case = load_case(args.case, args.set)
    _init_taichi(args)
    from rbcsph.build import build_simulation

    # Built as the run would be (its frames, renders and checkpoints are timed too), but never
    # run: nothing is written to its output folder.
    info = build_simulation(case).info()
    if args.json:
        print(json.dumps(plain(info, finite=True), indent=2, allow_nan=False))
        return 0
    rows = [
        ("case", f"{info['case']} ({info['dim']}-D, {'periodic' if info['periodic'] else 'walls'} sides)"),
        ("particles", f"{info['particles']} ({info['fluid_particles']} fluid, {info['wall_particles']} wall)"),
        ("Ra", f"{info['rayleigh']:.4g}"),
        ("Pr", f"{info['prandtl']:.4g}"),
        ("Gamma (aspect ratio)", f"{info['aspect_ratio']:g}"),
        ("U_ff", f"{info['free_fall_velocity']:.4g} m/s"),
        ("t_ff", f"{info['free_fall_time']:.4g} s"),
        ("diffusion time L^2/kappa", f"{info['diffusion_time']:.4g} s"),
        ("sound speed", f"{info['sound_speed']:.4g} m/s"),
        ("expected Mach", f"{info['expected_mach']:.3g}"),
        ("compression g L/c^2", f"{info['compression']:.3g}"),
        ("dt", f"{info['dt']:.4g} s ({info['dt_constraint']})"),
        ("steps", f"{_at_most(info)}{info['steps']} (t_end = {info['t_end']:g} s)"),
        ("predicted wall time", f"{_at_most(info)}{duration(info['predicted_wall_seconds'])} "
                                f"({info['measured_seconds_per_step'] * 1e3:.3g} ms per step, measured)"),
    ]
    ratios = [(label, info["property_contrasts"].get(key, {}).get("ratio")) for label, key in
              (("rho", "density"), ("mu", "viscosity"), ("lambda", "conductivity"), ("c_p", "heat_capacity_p"))]
    if any(value is not None for _, value in ratios):  # non-Boussinesq property contrasts
        rows.append(("hot/cold plate ratios", ", ".join(f"{label} {value:.4g}" for label, value in ratios
                                                        if value is not None)))
    width = max(len(label) for label, _ in rows)
    for label, value in rows:
        print(f"{label:<{width}}  {value}")
    for text in info["warnings"]:
        print(f"warning: {text}")
    return 0


def _fit_eos(args) -> int:
    from rbcsph.fluids import fit_eos

    try:
        result = fit_eos.fit_eos(args.fluid, args.temperature, args.pressure, args.order, args.samples,
                                 args.window_temperature, args.window_pressure, args.seed)
    except ValueError as exc:  # bad arguments, window across saturation, unknown fluid
        raise UserError(str(exc)) from None
    if args.save:
        try:
            fit_eos.save_fit_file(result, args.save)
        except OSError as exc:
            raise UserError(f"{args.save}: cannot write: {exc.strerror or exc}") from None
        result["saved"] = str(args.save)
    if args.json:
        print(json.dumps(plain(result, finite=True), indent=2, allow_nan=False))
    else:
        print(fit_eos.format_fit(result))
        if args.save:
            print(f"\nwrote {args.save}")
    return 0


def _delegate(args, module: str, function: str, **kwargs) -> int:
    """Call the renderer or plotter, imported only now (it needs matplotlib and co)."""
    import importlib

    out_dir = Path(args.out_dir)
    if not out_dir.is_dir():
        raise UserError(f"{out_dir}: no such output folder")
    os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")  # stdout: the written paths only
    try:
        target = getattr(importlib.import_module(f"rbcsph.output.{module}"), function)
    except (ModuleNotFoundError, AttributeError) as exc:  # not written yet, or a dependency missing
        ours = not isinstance(exc, ModuleNotFoundError) or exc.name == f"rbcsph.output.{module}"
        what = "is not available yet" if ours else f"needs the {exc.name!r} package"
        print(f"rbcsph: error: '{args.command}' {what} (rbcsph.output.{module}.{function})", file=sys.stderr)
        return 1
    try:
        paths = target(out_dir, **kwargs)
    except Exception as exc:
        if isinstance(exc, (UserError, FileNotFoundError)) or _fluid_error(exc):
            raise
        log.debug("%s failed", args.command, exc_info=True)
        print(f"rbcsph: {args.command} failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    for path in paths or ():
        print(path)
    return 0


def main(argv=None) -> int:
    """Entry point of ``python -m rbcsph``; returns the exit code (module docstring)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _parser()
    try:
        args = parser.parse_args(_normalise(argv))
    except SystemExit as exc:  # argparse: usage error (2) or --help (0)
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    logging.basicConfig(level=logging.INFO, format="%(levelname).1s %(name)s: %(message)s")
    if args.command == "resume":
        args.resume = args.resume or args.directory
        if not args.resume:
            print("rbcsph: error: resume needs the run's folder: rbcsph resume DIR", file=sys.stderr)
            return 2
    try:
        if args.command in ("run", "resume"):
            return _run(args, resume=args.command == "resume")
        if args.command == "sweep":
            return run_sweep_command(args)
        if args.command == "info":
            return _info(args)
        if args.command == "fit-eos":
            return _fit_eos(args)
        if args.command == "render":
            fields = ("temperature", "velocity") if args.field == "both" else (args.field,)
            return _delegate(args, "movies", "render_run", fields=fields, every=args.every, size=args.size,
                             movie=args.movie)
        return _delegate(args, "plots", "plot_run")
    except (CaseError, UserError) as exc:
        print(f"rbcsph: error: {exc}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f"rbcsph: error: {exc.filename or exc}: no such file", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # during set-up, before the handlers are in place
        print("rbcsph: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if _fluid_error(exc):  # names the key, not the file
            source = getattr(args, "case", None) or getattr(args, "resume", "")
            print(f"rbcsph: error: {source}: {exc}", file=sys.stderr)
            return 2
        log.debug("set-up failed", exc_info=True)
        print(f"rbcsph: run failed during set-up: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
