"""Taichi start-up: the only place in rbcsph that calls ``ti.init``.

Importing rbcsph never initialises Taichi or allocates fields; the CLI, the
tests and user scripts call :func:`init_taichi` once before building a solver.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import taichi as ti

log = logging.getLogger(__name__)

ARCHS = ("cpu", "cuda", "vulkan", "metal", "opengl", "gpu")
PRECISIONS = ("f64", "f32")


@dataclass(frozen=True)
class RuntimeSettings:
    """What :func:`init_taichi` was called with (recorded in run summaries)."""

    arch: str
    precision: str
    threads: int | None
    debug: bool


_current: RuntimeSettings | None = None


def init_taichi(
    arch: str = "cpu",
    precision: str = "f64",
    threads: int | None = None,
    debug: bool = False,
    offline_cache: bool = True,
) -> RuntimeSettings:
    """Initialise Taichi once for this process.

    Calling it again with the same settings is a no-op; with different
    settings it resets Taichi (every field and solver built before is then
    invalid, so do this only between independent runs).

    Parameters
    ----------
    arch : {"cpu", "cuda", "vulkan", "metal", "opengl", "gpu"}
    precision : {"f64", "f32"}
        Default floating-point type of every field and kernel. f64 is the
        default because helium runs resolve 1e-4 relative temperature
        differences on top of s ~ 1e4 J/(kg K).
    threads : int, optional
        CPU worker threads (``cpu_max_num_threads``); None lets Taichi choose.
    """
    global _current
    if arch not in ARCHS:
        raise ValueError(f"arch must be one of {ARCHS}, got {arch!r}")
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    if threads is not None and threads < 1:
        raise ValueError(f"threads must be >= 1, got {threads}")
    wanted = RuntimeSettings(arch, precision, threads, debug)
    if _current == wanted:
        return _current
    if _current is not None:
        log.info("re-initialising Taichi: %s -> %s", _current, wanted)
        ti.reset()
    kwargs = dict(
        arch=getattr(ti, arch),
        default_fp=ti.f64 if precision == "f64" else ti.f32,
        default_ip=ti.i32,
        debug=debug,
        offline_cache=offline_cache,
        random_seed=0,
        log_level=ti.WARN,
    )
    if threads is not None and arch == "cpu":
        kwargs["cpu_max_num_threads"] = threads
    ti.init(**kwargs)
    _current = wanted
    return _current


def device_path() -> bool:
    """Whether the passes take the code path of a GPU: gather loops instead of the CPU's
    pairs-once stripes, and the parallel cell-list sort. On for every arch but the CPU,
    and on the CPU with RBCSPH_DEVICE_PATH=1 (to test that path without a GPU)."""
    import os

    if _current is not None and _current.arch != "cpu":
        return True
    return os.environ.get("RBCSPH_DEVICE_PATH", "") == "1"


def current_settings() -> RuntimeSettings | None:
    """The settings of the live Taichi runtime, or None before :func:`init_taichi`."""
    return _current


#: Below this many particles the particle loops run serially whatever the thread count:
#: a parallel loop pays the thread pool's dispatch, which two threads win back only
#: between 20k and 40k particles (docs/performance.md, "How the design was reached").
PARALLEL_MIN_PARTICLES = 30_000


def serial_loops(count: int | None = None) -> bool:
    """Whether the particle loops over ``count`` particles should run serially in the
    calling thread: on the CPU with one thread, or with fewer than
    PARALLEL_MIN_PARTICLES particles: a parallel loop costs ~0.1 ms of thread-pool
    dispatch even for one worker, ~1 ms per step over the step's loops. Results agree
    with the parallel loops to round-off, not bitwise: LLVM compiles the serial loops
    differently (docs/performance.md, "Parallel loops: blocks of 512 and the thread pool")."""
    if _current is None or _current.arch != "cpu":
        return False
    return _current.threads == 1 or (count is not None and count < PARALLEL_MIN_PARTICLES)
