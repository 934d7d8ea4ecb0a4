"""From a case to a :class:`rbcsph.run.simulation.Simulation`: the one place that reads a case.

    sim = build_simulation(load_case("cases/quickstart.toml"))
    sim.run()

:func:`build_simulation` builds, in order: the fluid model (:mod:`rbcsph.build.fluid`),
the convection cell and its lattice (:mod:`rbcsph.setup.convection_cell`), the
hydrostatic particle state and the solver with its settings, the diagnostics,
the run's description and control, the scheduled outputs
(:mod:`rbcsph.build.outputs`); then it settles and perturbs the initial state
(:mod:`rbcsph.setup.initial_state`). Every default is the case schema's
(:mod:`rbcsph.config.case`).
"""

from __future__ import annotations

from pathlib import Path

from rbcsph.build import preflight
from rbcsph.build.fluid import build_fluid
from rbcsph.build.outputs import install_schedules
from rbcsph.config.case import load_case, physics_keys, resolved_toml
from rbcsph.fluids.model import FluidError
from rbcsph.physics.options import PhysicsOptions
from rbcsph.run.description import RunControl, RunDescription
from rbcsph.run.diagnostics import CellDiagnostics
from rbcsph.run.health import HealthSettings
from rbcsph.run.simulation import RESOLVED_CASE, Simulation
from rbcsph.setup import initial_state
from rbcsph.setup.convection_cell import lattice_points, make_geometry
from rbcsph.setup.lattice import LATTICES
from rbcsph.sph.integrator import TimeStepLimits
from rbcsph.sph.solver import Solver, SolverSettings

#: Automatic Lennard-Jones strength D / c^2 (Monaghan's 5 g H for a dam break is
#: ~0.025 c^2 at his c^2 = 200 g H; docs/method.md §4).
LENNARD_JONES_STRENGTH_OVER_C2 = 0.025


def build_simulation(case, output=None, write: bool = True, initialise: bool = True,
                     limits: preflight.Limits = preflight.Limits()) -> Simulation:  # fmt: skip
    """The run of ``case``, writing into ``output`` (default: the case's ``output.directory``).

    ``write=False`` keeps everything in memory (``rbcsph info``); ``initialise=False``
    skips settling and perturbing (a checkpoint will be loaded). A case that cannot run
    is refused with a UserError before anything is allocated (:mod:`rbcsph.build.preflight`;
    ``limits``: the memory allowed and whether to force an absurd step count).
    """
    with preflight.numbers_of(case):
        fluid = build_fluid(case)
    preflight.check_fluid(case, fluid)
    preflight.check_time_step(case, fluid, limits)
    geometry = _geometry(case)
    preflight.check_memory(case, geometry, limits)
    plates = initial_state.Plates(case.plates.t_hot, case.plates.t_cold, geometry.height)
    position, kind, plate, wall_normals = lattice_points(geometry)
    with preflight.numbers_of(case, eos_range=True):
        state = initial_state.hydrostatic_particles(fluid, plates, position, kind, plate, wall_normals,
                                                    geometry.particle_volume)  # fmt: skip
        settings = solver_settings(case, geometry, fluid, state.reference_pressure)
        solver = Solver(settings, fluid.eos, fluid.transport, state.particles)
        solver.adjust_masses(state.density_at, uniform=True)
    preflight.check_steps(case, solver.dt, f"the solver's {solver.dt_constraint} limit", limits)
    simulation = Simulation(solver, fluid, geometry, plate, CellDiagnostics(solver, fluid, geometry, plate),
                            _description(case, geometry, fluid), run_control(case), health_settings(case),
                            Path(output if output is not None else case.output.directory), write,
                            resolved_toml(case))  # fmt: skip
    install_schedules(simulation, case)
    if initialise:
        initial_state.settle(solver, fluid, plates, case.initial.settle_time)
        initial_state.perturb(solver, fluid, plates, perturbation(case, fluid, geometry.height))
    return simulation


def resume_simulation(directory, overrides=(), limits: preflight.Limits = preflight.Limits()) -> Simulation:
    """The run in ``directory``, continued from its checkpoint (``overrides``: ``--set`` lines)."""
    directory = Path(directory)
    check_run_files(directory)
    simulation = build_simulation(load_case(directory / RESOLVED_CASE, overrides), output=directory,
                                  initialise=False, limits=limits)  # fmt: skip
    simulation.load_checkpoint()
    return simulation


def check_run_files(directory: Path) -> None:
    """The files a resumed run reads back and appends to: readable, or a DamagedFile naming them."""
    from rbcsph.output.files import DIAGNOSTICS, read_diagnostics_rows
    from rbcsph.output.vtu import KINDS, read_pvd

    if (directory / DIAGNOSTICS).exists():
        read_diagnostics_rows(directory / DIAGNOSTICS)
    for kind in KINDS:
        if (directory / f"{kind}.pvd").exists():
            read_pvd(directory / f"{kind}.pvd")


def _geometry(case):
    res, cell = case.resolution, case.cell
    lattice = LATTICES[case.dim][0] if res.lattice == "auto" else res.lattice
    ratios = (cell.aspect_ratio,) if case.dim == 2 else (cell.aspect_ratio, cell.depth_ratio)
    # The lattice needs the support before it knows its own spacing: the nominal one, ratio L / n.
    nominal_support = 2.0 * res.smoothing_ratio * cell.height / res.particles_per_height
    geometry = make_geometry(case.dim, cell.height, ratios, cell.sides == "periodic", res.particles_per_height,
                             lattice, nominal_support, res.wall_layers)  # fmt: skip
    support = 2.0 * res.smoothing_ratio * geometry.spacing
    if geometry.periodic:  # the cell list needs three supports across a periodic axis
        for width, key in zip(geometry.widths, ("cell.aspect_ratio", "cell.depth_ratio")):
            if width < 3.0 * support:
                raise FluidError(key, f"the periodic width {width:.4g} m is less than three kernel supports "
                                 f"({3 * support:.4g} m): widen the cell or raise resolution.particles_per_height")  # fmt: skip
    return geometry


def solver_settings(case, geometry, fluid, reference_pressure: tuple) -> SolverSettings:
    """The solver's settings: kernel, domain, physics options and time-step limits."""
    periodic = (geometry.periodic,) * (case.dim - 1) + (False,)
    smoothing_length = case.resolution.smoothing_ratio * geometry.spacing
    return SolverSettings(case.dim, smoothing_length, geometry.lower, geometry.upper, periodic,
                          physics_options(case, geometry, fluid, reference_pressure), time_step_limits(case.numerics))  # fmt: skip


def physics_options(case, geometry, fluid, reference_pressure: tuple) -> PhysicsOptions:
    n, g = case.numerics, geometry
    return PhysicsOptions(gravity=(0.0,) * (case.dim - 1) + (-fluid.gravity,),
                          background_pressure=fluid.background_pressure,
                          conduction=n.conduction, viscosity=n.viscosity, pressure_force=True,
                          wall_min_distance=0.25 * min(g.spacings),
                          reference_pressure=reference_pressure,
                          particle_spacing=g.spacing,
                          artificial_pressure=n.artificial_pressure,
                          artificial_pressure_exponent=n.artificial_pressure_exponent,
                          lennard_jones_strength=lennard_jones_strength(case, fluid),
                          lennard_jones_radius=n.lennard_jones_range * g.spacing,
                          lennard_jones_wall_radius=(n.lennard_jones_wall_range or 0.0) * g.spacing,
                          lennard_jones_fluid=n.lennard_jones_pairs == "all",
                          wall_surfaces=g.wall_surfaces(),
                          surface_barrier_radius=n.surface_barrier_range * g.spacing,
                          side_wall_heat=n.side_wall_heat, particle_shifting=n.particle_shifting)  # fmt: skip


def time_step_limits(numerics) -> TimeStepLimits:
    """The time-step factors of a case's ``[numerics]`` (``Numerics()``: the schema's defaults)."""
    n = numerics
    return TimeStepLimits(cfl=n.cfl, viscous=n.viscous_number, heat=n.heat_number, force=n.force_number, fixed_dt=n.dt)


def lennard_jones_strength(case, fluid) -> float:
    """D of the Lennard-Jones core and wall barrier: given, or LENNARD_JONES_STRENGTH_OVER_C2 c^2."""
    n = case.numerics
    if not n.lennard_jones:
        return 0.0
    return n.lennard_jones_strength or LENNARD_JONES_STRENGTH_OVER_C2 * fluid.sound_speed**2


def perturbation(case, fluid, height: float) -> initial_state.Perturbation:
    init = case.initial
    return initial_state.Perturbation(init.perturbation, init.amplitude * fluid.temperature_difference,
                                      init.wavenumber / height, case.run.seed)  # fmt: skip


def run_control(case) -> RunControl:
    o = case.output
    return RunControl(t_end=case.run.t_end, max_steps=case.run.max_steps, output_interval=o.interval,
                      diagnostics_every=o.diagnostics_every, checkpoint_every=o.checkpoint_every,
                      render_every=case.render.every, on_escape=case.run.on_escape,
                      average_window=o.average_window, steady_window=case.run.steady_window,
                      steady_tolerance=case.run.steady_tolerance)  # fmt: skip


def health_settings(case) -> HealthSettings:
    n = case.numerics
    return HealthSettings(fixed_dt=n.dt, cfl=n.cfl, surface_barrier=n.lennard_jones, on_escape=case.run.on_escape)


def _description(case, geometry, fluid) -> RunDescription:
    return RunDescription(case_name=case.name, dim=case.dim, height=geometry.height, widths=tuple(geometry.widths),
                          aspect_ratio=case.cell.aspect_ratio, periodic=geometry.periodic, spacing=geometry.spacing,
                          particles_per_height=case.resolution.particles_per_height, t_hot=case.plates.t_hot,
                          t_cold=case.plates.t_cold, rayleigh=fluid.rayleigh, prandtl=fluid.prandtl,
                          free_fall_velocity=fluid.free_fall_velocity, case_resolved=case.to_dict(),
                          physics=physics_keys(case))  # fmt: skip
