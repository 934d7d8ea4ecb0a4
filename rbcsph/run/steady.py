"""When a run is steady: the two halves of a trailing window agree.

A window of the diagnostics series is steady when, for each of :data:`QUANTITIES`, the
means over its first and second halves differ by less than a tolerance relative to the
window's mean. Re is among them because the Nusselt numbers of a cell that has not yet
started to convect are flat at 1 while its kinetic energy still grows by decades.
:class:`SteadyWatch` applies the test to the last ``window`` seconds after every
diagnostics row and ends the run at the first row where it holds (``run.steady_window``,
docs/validation.md §4 "Time to solution").
"""

from __future__ import annotations

import numpy as np

QUANTITIES = ("nusselt_bottom", "nusselt_top", "nusselt_volume", "reynolds")
#: Fewest rows per half for the halves' means to count.
MIN_ROWS_PER_HALF = 5


def relative_change(difference: float, mean: float) -> float:
    """The halves' difference over the window's mean (0 or inf where that mean is 0)."""
    return float(difference / abs(mean)) if mean != 0 else (0.0 if difference == 0 else np.inf)


def halves_changes(times, series: dict, start: float, end: float) -> dict[str, float] | None:
    """(second-half mean − first-half mean) / window mean of each of QUANTITIES over the
    rows with ``start <= time <= end``; None where a half has fewer than MIN_ROWS_PER_HALF rows."""
    times = np.asarray(times, dtype=float)
    window = (times >= start) & (times <= end)
    second = window & (times >= 0.5 * (start + end))
    first = window & ~second
    if first.sum() < MIN_ROWS_PER_HALF or second.sum() < MIN_ROWS_PER_HALF:
        return None
    changes = {}
    for name in QUANTITIES:
        values = np.asarray(series[name], dtype=float)
        mean = values[window].mean()
        difference = values[second].mean() - values[first].mean()
        changes[name] = relative_change(difference, mean)
    return changes


class SteadyWatch:
    """Whether the last ``window`` seconds of the rows seen so far are steady within ``tolerance``.

    ``add(row)`` after each diagnostics row; ``steady`` is then the changes of the first
    steady window (and stays set), ``None`` before. The halves' means come from running
    sums over every row seen, so a row costs two binary searches, not a pass over the
    window (halves_changes's test on the same rows, to round-off).
    """

    def __init__(self, window: float, tolerance: float):
        self.window, self.tolerance = window, tolerance
        self.steady: dict | None = None
        self.window_start: float | None = None
        self.count = 0
        self._times = np.empty(1024)
        self._sums = np.zeros((1025, len(QUANTITIES)))  # _sums[k]: sum of the first k rows

    def __repr__(self):
        return f"SteadyWatch(window={self.window:g} s, tolerance={self.tolerance:g}, steady={self.steady is not None})"

    def load(self, series: dict) -> None:
        """The rows of a resumed run's diagnostics (a dict of column arrays), tested as they were written."""
        if not series:
            return
        names = ("time", *QUANTITIES)
        for values in zip(*(series[name] for name in names)):
            self.add(dict(zip(names, values)))

    def _append(self, now: float, values) -> None:
        if self.count == self._times.size:
            self._times = np.concatenate([self._times, np.empty(self._times.size)])
            self._sums = np.concatenate([self._sums, np.zeros((self._times.size - self.count, len(QUANTITIES)))])
        self._times[self.count] = now
        self._sums[self.count + 1] = self._sums[self.count] + values
        self.count += 1

    def add(self, row: dict) -> bool:
        """Record a row; True once the window that ends at it (or an earlier one) is steady."""
        if self.steady is not None:
            return True
        now = float(row["time"])
        self._append(now, [float(row[name]) for name in QUANTITIES])
        if now < self.window:  # the window reaches back to the start
            return False
        times, start = self._times[: self.count], now - self.window
        first = int(np.searchsorted(times, start, side="left"))
        middle = int(np.searchsorted(times, 0.5 * (start + now), side="left"))
        last = self.count  # rows after ``now`` do not exist yet
        if middle - first < MIN_ROWS_PER_HALF or last - middle < MIN_ROWS_PER_HALF:
            return False
        s = self._sums
        mean = (s[last] - s[first]) / (last - first)
        difference = (s[last] - s[middle]) / (last - middle) - (s[middle] - s[first]) / (middle - first)
        changes = {name: relative_change(difference[k], mean[k]) for k, name in enumerate(QUANTITIES)}
        if all(abs(c) < self.tolerance for c in changes.values()):
            self.steady, self.window_start = changes, start
            return True
        return False
