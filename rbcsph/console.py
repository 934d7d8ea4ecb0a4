"""The console side of a run: its progress display and its signal handling (SIGINT/SIGTERM)."""

from __future__ import annotations

import logging
import math
import signal
import sys
import threading
import time

log = logging.getLogger("rbcsph")

EXIT_SIGNAL = {signal.SIGINT: 130, signal.SIGTERM: 143}


def duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "n/a"
    if seconds < 120:
        return f"{seconds:.3g} s"
    return f"{seconds / 60:.3g} min" if seconds < 7200 else f"{seconds / 3600:.3g} h"


class Progress:
    """``progress(record)`` callback: a tqdm bar over simulated time, or a compact
    line every ~10 % (of t_end, or of max_steps when that comes first)."""

    def __init__(self, sim, bar: bool):
        control, s = sim.control, sim.solver
        self.t_end, self.max_steps, self.last = control.t_end, control.max_steps, None
        self.started, self.start_step = time.perf_counter(), s.step_count
        self.mark = math.floor(10 * self._fraction(s.time, s.step_count)) + 1
        self.bar = None
        if bar:
            from tqdm import tqdm

            self.bar = tqdm(total=self.t_end, initial=s.time, file=sys.stderr, dynamic_ncols=True,
                            bar_format="{l_bar}{bar}| t = {n:.4g}/{total:.4g} s [{elapsed}<{remaining}{postfix}]")

    def _fraction(self, t: float, step: int) -> float:
        return max(t / self.t_end, step / self.max_steps if self.max_steps else 0.0)

    def __call__(self, record: dict) -> None:
        self.last = record
        if self.bar is not None:
            self.bar.update(record["time"] - self.bar.n)
            self.bar.set_postfix(Nu_bottom=f"{record['nusselt_bottom']:.3f}", Nu_top=f"{record['nusselt_top']:.3f}",
                                 Mach=f"{record['mach_max']:.3f}", escaped=record["escaped"], refresh=False)
            return
        fraction = self._fraction(record["time"], record["step"])
        if fraction * 10 >= self.mark * (1 - 1e-9):
            self.mark = math.floor(10 * fraction + 1e-9) + 1
            print(f"{100 * fraction:3.0f} %  step {record['step']}  t = {record['time']:.4g} s  "
                  f"Nu_bottom {record['nusselt_bottom']:.3f}  Nu_top {record['nusselt_top']:.3f}  "
                  f"Mach {record['mach_max']:.3f}  escaped {record['escaped']}  "
                  f"[{duration(time.perf_counter() - self.started)}]", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class Interrupted(Exception):
    """SIGINT or SIGTERM during set-up (compiling, settling): nothing to finish first."""


class Signals:
    """SIGINT/SIGTERM during set-up (``immediate``) end it at once; during the run they set
    a flag that ``Simulation.run`` polls after each step, and a second signal aborts at
    once. The previous handlers come back on exit."""

    def __init__(self):
        self.received, self._old, self.immediate = None, {}, True

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():  # signal() works only there
            for number in EXIT_SIGNAL:
                self._old[number] = signal.signal(number, self._handle)
        return self

    def _handle(self, number, frame):
        if self.immediate:
            self.received = signal.Signals(number)
            raise Interrupted(number)
        if self.received is not None:
            raise KeyboardInterrupt
        self.received = signal.Signals(number)
        log.info("%s: stopping after the current step (again to abort)", self.received.name)

    def __exit__(self, *exc):
        for number, handler in self._old.items():
            signal.signal(number, handler)
