"""Shared test set-up: one Taichi runtime (CPU, f64) for the whole session.

Taichi compiles each kernel on first use, and each new data-oriented object is
a new template instance; tests therefore build few solvers and share them.
"""

import pytest

from rbcsph.config.runtime import init_taichi


@pytest.fixture(scope="session", autouse=True)
def taichi_runtime():
    return init_taichi(arch="cpu", precision="f64")
