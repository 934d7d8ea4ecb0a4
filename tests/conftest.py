"""Shared test set-up: one Taichi runtime (CPU, f64) for the whole session, and the
standard small convection cell.

Taichi compiles each kernel on first use, and each new data-oriented object is
a new template instance; tests therefore build few solvers and share them. The
standard cell is the quick start at 12 particles per height with a short
settling run: the tests that need a running convection cell (outputs, rendering,
failures) build it, so that its kernels compile once.
"""

import os
import tomllib
from pathlib import Path

import pytest

from rbcsph.config.case import case_from_dict
from rbcsph.config.runtime import init_taichi

QUICKSTART = Path(__file__).resolve().parents[1] / "cases" / "quickstart.toml"

# Each pytest-xdist worker (and the runs it starts) keeps its own Taichi kernel cache: two
# processes cannot hold one cache's lock at once, and the one that fails skips saving.
_worker = os.environ.get("PYTEST_XDIST_WORKER")
if _worker and "TI_OFFLINE_CACHE_FILE_PATH" not in os.environ:
    os.environ["TI_OFFLINE_CACHE_FILE_PATH"] = str(Path.home() / ".cache" / "taichi" / f"ticache-{_worker}")


@pytest.fixture(scope="session", autouse=True)
def taichi_runtime():
    return init_taichi(arch="cpu", precision="f64")


def standard_case(**sections):
    """The standard small cell (the quick start at 12 particles per height, 0.5 acoustic
    times of settling, no live rendering); ``sections``: tables whose keys replace its own."""
    data = tomllib.loads(QUICKSTART.read_text())
    data["resolution"]["particles_per_height"] = 12
    data.setdefault("initial", {})["settle_time"] = 0.5
    data["render"]["every"] = 0
    for section, values in sections.items():
        data.setdefault(section, {}).update(values)
    return case_from_dict(data, source=str(QUICKSTART))


@pytest.fixture(scope="session")
def small_case():
    """:func:`standard_case`, as a fixture."""
    return standard_case
