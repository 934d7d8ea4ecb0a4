"""The scheduled actions of a run, from the case's ``[output]`` and ``[render]`` tables.

In the order they run at a step where several are due (and all at the start of
a fresh run): the diagnostics row every ``output.diagnostics_every`` steps; at
every output time (``output.interval``) the health check, which raises before
anything of a bad state is kept, then the particle frame, the rendered frame
every ``render.every`` outputs and the checkpoint every
``output.checkpoint_every`` outputs; at the end of a run, the plots. Runs that
write nothing (``write=False``) keep the diagnostics and the health check only.
"""

from __future__ import annotations

import logging

from rbcsph.run.health import check_state
from rbcsph.run.schedules import EverySteps, EveryTime, Scheduled
from rbcsph.run.simulation import Simulation

log = logging.getLogger("rbcsph")


def install_schedules(simulation: Simulation, case) -> None:
    o, render = case.output, case.render
    add = simulation.schedules.add
    add(Scheduled("diagnostics", EverySteps(o.diagnostics_every), Simulation.record_diagnostics))
    add(Scheduled("health", EveryTime(o.interval), check_state))
    if not simulation.write:
        return
    from rbcsph.output.vtu import ParticleWriter

    add(Scheduled("frames", EveryTime(o.interval), ParticleWriter(simulation.output, o.write_walls)))
    if render.every > 0:  # frames drawn during the run
        from rbcsph.output.movies import LiveRenderer

        add(Scheduled("render", EveryTime(o.interval, render.every), LiveRenderer(render.fields, render.size)))
    add(Scheduled("checkpoint", EveryTime(o.interval, o.checkpoint_every), Simulation.save_checkpoint))
    simulation.at_end.append(plot_outputs)


def plot_outputs(simulation: Simulation) -> None:
    """The end-of-run plots (Nu, kinetic energy, temperature profile); a plotting
    problem is reported, never turned into a failed run."""
    try:
        from rbcsph.output.plots import plot_run

        for path in plot_run(simulation.output):
            log.info("wrote %s", path)
    except Exception as error:  # noqa: BLE001 - the run itself succeeded
        log.warning("no plots: %s: %s", type(error).__name__, error)
