"""When a run counts as steady (rbcsph.run.steady): the halves' test against series whose answer is known."""

import math

import numpy as np
import pytest

from rbcsph.run.steady import QUANTITIES, SteadyWatch, halves_changes


def series_of(times, values):
    return {name: values for name in QUANTITIES}


def test_halves_changes_of_a_ramp():
    """v = a + b t over [0, W]: the halves' means are a + bW/4 and a + 3bW/4, the window's a + bW/2."""
    a, b, width = 2.0, 0.3, 4.0
    times = np.linspace(0.0, width, 4001)
    changes = halves_changes(times, series_of(times, a + b * times), 0.0, width)
    assert set(changes) == set(QUANTITIES)
    expected = (b * width / 2) / (a + b * width / 2)
    assert changes["nusselt_bottom"] == pytest.approx(expected, rel=1e-3)


def test_halves_changes_needs_rows_in_both_halves():
    times = np.arange(8.0)
    assert halves_changes(times, series_of(times, np.ones(8)), 0.0, 7.0) is None  # 4 rows per half
    times = np.arange(10.0)
    assert halves_changes(times, series_of(times, np.ones(10)), 0.0, 9.0) == {n: 0.0 for n in QUANTITIES}


def feed(watch, times, values):
    for t, v in zip(times, values):
        if watch.add({"time": t, **{n: v for n in QUANTITIES}}):
            return t
    return None


def test_a_jump_is_steady_once_the_first_half_has_left_it():
    """Values 1 before t0 (< W: no window lies before it), 2 after: a window [t - W, t] is steady
    when the fraction f of its first half before t0 gives f / (2 - f / 2) < tol, i.e. from
    t = t0 + W (1 - f / 2)."""
    t0, width, tolerance, dt = 0.5, 2.0, 0.02, 1e-3
    times = np.arange(0.0, 20.0, dt)
    found = feed(SteadyWatch(width, tolerance), times, np.where(times < t0, 1.0, 2.0))
    f = 4 * tolerance / (2 + tolerance)  # the root of f / (2 - f / 2) = tol
    assert found == pytest.approx(t0 + width * (1 - f / 2), abs=2 * dt)


def test_growth_and_decay_are_never_steady():
    """Exponential growth (a cell before it convects) and decay (a cell going to rest) change
    by the same factor in every window: never steady, however long."""
    times = np.arange(0.0, 50.0, 0.01)
    for rate in (0.05, -0.05):
        assert feed(SteadyWatch(5.0, 0.02), times, np.exp(rate * times)) is None
    # the same growth is steady with a tolerance above its halves' change, 2 tanh(rate W / 4)
    change = 2 * math.tanh(0.05 * 5.0 / 4)
    assert feed(SteadyWatch(5.0, 1.01 * change), times, np.exp(0.05 * times)) == pytest.approx(5.0, abs=0.011)


def test_loaded_rows_decide_as_rows_fed_one_by_one():
    """A resumed run loads its diagnostics and must stop where an unbroken run stops."""
    rng = np.random.default_rng(3)
    times = np.arange(0.0, 30.0, 0.05)
    values = 1.0 + np.exp(-times / 3.0) + 0.004 * rng.standard_normal(times.size)
    unbroken = feed(SteadyWatch(4.0, 0.01), times, values)
    assert unbroken is not None and 10.0 < unbroken < 30.0
    cut = int(np.searchsorted(times, unbroken)) - 20
    resumed = SteadyWatch(4.0, 0.01)
    resumed.load({"time": times[:cut], **{n: values[:cut] for n in QUANTITIES}})
    assert resumed.steady is None
    assert feed(resumed, times[cut:], values[cut:]) == unbroken


def test_the_running_sums_give_the_halves_test_of_the_window():
    """SteadyWatch (running sums, 3,000 rows: its buffers grow twice) decides at the first row
    where halves_changes over that row's window passes, with the same changes to round-off."""
    rng = np.random.default_rng(5)
    times = np.cumsum(rng.uniform(0.005, 0.015, 3000))
    values = {name: 2.0 + np.exp(-times / (4.0 + k)) + 0.01 * rng.standard_normal(times.size)
              for k, name in enumerate(QUANTITIES)}  # fmt: skip
    watch, window, tolerance = SteadyWatch(6.0, 0.01), 6.0, 0.01
    for i, now in enumerate(times):
        decided = watch.add({"time": now, **{n: v[i] for n, v in values.items()}})
        expected = None
        if now >= window:
            expected = halves_changes(times[: i + 1], {n: v[: i + 1] for n, v in values.items()}, now - window, now)
        if decided:
            assert expected is not None and all(abs(c) < tolerance for c in expected.values())
            assert watch.steady == pytest.approx(expected, rel=1e-9, abs=1e-12)
            break
        assert expected is None or not all(abs(c) < tolerance for c in expected.values())
    assert watch.steady is not None and i > 1024
