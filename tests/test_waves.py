"""Effective viscosity and conductivity from decaying waves in a periodic box
(docs/physics.md §3): a shear wave v_y = U sin(k x) must decay at nu k^2 and a
temperature wave T = T0 + dT sin(k x) at kappa k^2, within 3 %, in 2-D
(hexagonal lattice) and 3-D (bcc lattice) at the default h/dr (2.2 in 2-D, 2.0 in 3-D).

Both are measured twice: as the instantaneous rate of the operators (the
Rayleigh quotient of dv/dt and dT/dt on the mode) and as the exponential decay
of the mode amplitude over 0.3 decay times of integration.
"""

import numpy as np
import pytest

from rbcsph.setup.boxes import box_length, periodic_box
from rbcsph.fluids.eos import IsobaricEOS, LinearLaw
from rbcsph.setup.lattice import default_smoothing_ratio
from rbcsph.build.simulation import time_step_limits
from rbcsph.config.schema import Numerics
from rbcsph.physics.options import PhysicsOptions
from rbcsph.fluids.transport import ConstantTransport

KINEMATIC_VISCOSITY = 0.1  # m^2/s, with dr = 1 m
DIFFUSIVITY = 0.1
VELOCITY_AMPLITUDE = 1e-5
TEMPERATURE_AMPLITUDE = 1e-3
BOXES = {2: ("hexagonal", (64, 32)), 3: ("bcc", (20, 10, 10))}  # 3-D: y, z over three supports


def make_wave_box(dim, lattice, cells, smoothing_ratio=None):
    wavenumber = 2 * np.pi / box_length(lattice, cells, 1.0)[0]
    # Nearly incompressible, nearly no expansion: the two modes decouple.
    eos = IsobaricEOS(
        LinearLaw(density=1.0, expansion=1e-6, heat_capacity=1.0, reference_temperature=1.0),
        pressure=1.0,
        sound_speed=0.2,
    )
    transport = ConstantTransport(KINEMATIC_VISCOSITY * 1.0, DIFFUSIVITY * 1.0 * 1.0)

    def velocity(x):
        v = np.zeros_like(x)
        v[:, 1] = VELOCITY_AMPLITUDE * np.sin(wavenumber * x[:, 0])
        return v

    solver = periodic_box(
        eos,
        transport,
        cells,
        spacing=1.0,
        smoothing_ratio=smoothing_ratio or default_smoothing_ratio(dim),
        lattice=lattice,
        temperature=lambda x: 1.0 + TEMPERATURE_AMPLITUDE * np.sin(wavenumber * x[:, 0]),
        velocity=velocity,
        physics=PhysicsOptions.bare(dim),
        time_step=time_step_limits(Numerics()),
    )
    return solver, wavenumber


def mode_amplitudes(solver, wavenumber):
    """Projections of v_y and T - <T> on sin(k x)."""
    x = solver.get("position")
    mode = np.sin(wavenumber * x[:, 0])
    norm = np.sum(mode * mode)
    temperature = solver.get("temperature")
    return (
        np.sum(solver.get("velocity")[:, 1] * mode) / norm,
        np.sum((temperature - temperature.mean()) * mode) / norm,
    )


def instantaneous_rates(solver, wavenumber):
    """-<dv_y/dt, mode>/<v_y, mode> and the same for T (dT/dt = T dS/dt / (m c_V))."""
    x = solver.get("position")
    mode = np.sin(wavenumber * x[:, 0])
    velocity_amplitude, temperature_amplitude = mode_amplitudes(solver, wavenumber)
    norm = np.sum(mode * mode)
    dvdt = np.sum(solver.get("acceleration")[:, 1] * mode) / norm
    temperature_rate = solver.get("temperature") * solver.get("entropy_rate") / solver.get("mass")  # / c_V = 1
    dTdt = np.sum(temperature_rate * mode) / norm
    return -dvdt / velocity_amplitude, -dTdt / temperature_amplitude


@pytest.fixture(scope="module", params=[2, 3], ids=["2d-hexagonal", "3d-bcc"])
def wave_run(request):
    dim = request.param
    lattice, cells = BOXES[dim]
    solver, k = make_wave_box(dim, lattice, cells)
    density = solver.get("density").mean()
    nu_k2 = KINEMATIC_VISCOSITY / density * k * k
    kappa_k2 = DIFFUSIVITY / density * k * k
    initial = instantaneous_rates(solver, k)
    times, amplitudes = [0.0], [mode_amplitudes(solver, k)]
    while solver.time < 0.3 / nu_k2:
        solver.run(steps=10)
        times.append(solver.time)
        amplitudes.append(mode_amplitudes(solver, k))
    log_amplitude = np.log(np.asarray(amplitudes))
    fitted = [-np.polyfit(times, log_amplitude[:, m], 1)[0] for m in range(2)]
    return {
        "initial_viscosity": initial[0] / nu_k2,
        "initial_conductivity": initial[1] / kappa_k2,
        "decay_viscosity": fitted[0] / nu_k2,
        "decay_conductivity": fitted[1] / kappa_k2,
    }


@pytest.mark.parametrize(
    "measure", ["initial_viscosity", "decay_viscosity", "initial_conductivity", "decay_conductivity"]
)
def test_effective_transport_within_three_percent(wave_run, measure):
    assert wave_run[measure] == pytest.approx(1.0, abs=0.03), f"{measure}: {wave_run[measure]:.4f}"


def test_square_lattice_viscosity_is_anisotropic():
    """The measured lattice effect behind the default lattice choice: on a
    square lattice the central-force viscosity of an axis-aligned shear wave is
    0.88 of the input at h/dr = 1.5 (docs/method.md §1); conduction stays accurate."""
    solver, k = make_wave_box(2, "square", (48, 48), smoothing_ratio=1.5)
    density = solver.get("density").mean()
    viscosity, conductivity = instantaneous_rates(solver, k)
    assert viscosity / (KINEMATIC_VISCOSITY / density * k * k) == pytest.approx(0.88, abs=0.01)
    assert conductivity / (DIFFUSIVITY / density * k * k) == pytest.approx(0.99, abs=0.01)
