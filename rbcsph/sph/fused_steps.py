"""Several velocity-Verlet steps in one kernel launch, for runs whose loops are serial.

Step by step, a step is ten kernel launches (kick-drift, sort, permutation, two stripe
phases of each pass, kick, the time step) with Python between them. Below
PARALLEL_MIN_PARTICLES, or on one thread, every particle loop runs serially anyway
(rbcsph.config.runtime.serial_loops), and the launches and the Python between them
were most of a small run's step (docs/performance.md, "Small runs"). Here the same
Taichi functions run inside one serial ``while`` loop: each step, its time step
(:meth:`rbcsph.sph.integrator.VelocityVerlet.next_time_step`, which the step-by-step
path launches too) and the landing on an end time, until a step budget, an end time
or a stop time is reached. The result equals the step-by-step path to round-off
(tests/test_fused_steps.py).
"""

import taichi as ti

from rbcsph.sph.integrator import CONSTRAINTS

FIXED = CONSTRAINTS.index("fixed")


@ti.data_oriented
class FusedSteps:
    """The step loop of a :class:`rbcsph.sph.solver.Solver` in Taichi scope (CPU, serial
    loops, pairs-once passes)."""

    def __init__(self, particles, cells, physics, integrator):
        self.particles, self.cells, self.physics, self.integrator = particles, cells, physics, integrator

    @ti.kernel
    def _advance(self, max_steps: ti.i32, time: ti.f64, dt: float, t_continue: ti.f64, t_end: ti.f64,
                 t_stop: ti.f64) -> ti.types.vector(5, ti.f64):  # fmt: skip
        # The clock is f64 at either precision; the return type says ti.f64, not ``float``,
        # which at import time (before ti.init) would mean f32.
        steps, constraint, bad = 0, FIXED, 0.0
        t, step = time, dt
        while steps < max_steps and t < t_continue:
            if t + step > t_end:
                step = t_end - t
            self.integrator.kick_drift_loops(step)
            self.cells.bin_loops(self.particles.position)
            self.particles.permute_loops(self.cells.order)
            self.physics.compute_loops()
            self.integrator.kick_loops(step)
            t += step
            steps += 1
            step, constraint, bad = self.integrator.next_time_step()
            if bad > 0.0 or not (step > 0.0 and step < 1e300) or t >= t_stop:
                break
        return ti.Vector([steps, t, step, constraint, bad], ti.f64)

    def advance(self, max_steps: int, time: float, dt: float, t_end: float, t_stop: float):
        """Up to ``max_steps`` steps from ``time`` with ``dt``, the last shortened to land on
        ``t_end``, ending after the step that reaches ``t_stop``. Returns (steps, time, next
        dt, its constraint's name, non-finite count)."""
        result = self._advance(max_steps, time, dt, t_end * (1 - 1e-12), t_end, t_stop)
        steps, time, dt, constraint, bad = (float(v) for v in result)
        return int(steps), time, dt, CONSTRAINTS[int(constraint)], int(bad)
