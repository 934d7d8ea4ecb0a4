"""Wendland C2 kernel: normalisation, derivative, compact support (docs/physics.md §1)."""

import math

import numpy as np
import pytest
from scipy import integrate

from rbcsph.sph.kernel import NORMALISATION, WendlandC2
from rbcsph.sph.lattice_sums import lattice_conductivity

SPHERE_AREA = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}  # surface of the unit sphere in d dims


def radial_integral(f, h, dim):
    """Integral of a radial function over R^d: S_d * int_0^2h f(r) r^(d-1) dr."""
    value, _ = integrate.quad(lambda r: f(r) * r ** (dim - 1), 0.0, 2.0 * h, epsabs=1e-14, epsrel=1e-13, limit=200)
    return SPHERE_AREA[dim] * value


@pytest.fixture(scope="module")
def kernels():
    return {dim: WendlandC2(dim, 0.37) for dim in (1, 2, 3)}


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_integral_is_one(kernels, dim):
    kernel = kernels[dim]
    integral = radial_integral(lambda r: kernel.evaluate(r)["value"][0], kernel.h, dim)
    assert integral == pytest.approx(1.0, abs=1e-10)


@pytest.mark.parametrize("dim, printed_integral", [(1, 1.4), (2, 1.5333), (3, 1.6)])
def test_thesis_printed_form_is_not_normalised(dim, printed_integral):
    """The thesis's (1.6) with (1 + 4q) integrates to 1.4 / 1.53 / 1.6: why (1 + 2q) is used."""
    h = 1.0
    printed = lambda r: NORMALISATION[dim] / h**dim * (1 - r / (2 * h)) ** 4 * (1 + 4 * r / h)
    assert radial_integral(printed, h, dim) == pytest.approx(printed_integral, abs=1e-3)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_second_moment(kernels, dim):
    """int r W'(r) dV = -d: the continuum value the conduction and viscosity sums rely on."""
    kernel = kernels[dim]
    moment = radial_integral(lambda r: r * kernel.evaluate(r)["derivative"][0], kernel.h, dim)
    assert moment == pytest.approx(-dim, rel=1e-10)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_derivative_matches_finite_differences(kernels, dim):
    kernel = kernels[dim]
    r = np.linspace(0.01, 1.99, 97) * kernel.h
    step = 1e-6 * kernel.h
    values = kernel.evaluate(r)
    numerical = (kernel.evaluate(r + step)["value"] - kernel.evaluate(r - step)["value"]) / (2 * step)
    scale = np.abs(values["derivative"]).max()
    np.testing.assert_allclose(values["derivative"], numerical, atol=1e-8 * scale)
    np.testing.assert_allclose(values["derivative_over_r"] * r, values["derivative"], rtol=1e-12)
    assert np.all(values["derivative"] <= 0.0)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_compact_support(kernels, dim):
    kernel = kernels[dim]
    outside = kernel.evaluate(np.array([2.0, 2.0 + 1e-12, 2.5, 10.0]) * kernel.h)
    assert np.all(outside["value"] == 0.0) and np.all(outside["derivative"] == 0.0)
    inside = kernel.evaluate(np.array([0.0, 1.0, 1.999]) * kernel.h)
    assert np.all(inside["value"] > 0.0)
    # W(0) = alpha_d / h^d and the kernel vanishes smoothly (C2) at 2h.
    assert inside["value"][0] == pytest.approx(NORMALISATION[dim] / kernel.h**dim, rel=1e-14)
    near_edge = kernel.evaluate((2.0 - np.array([1e-3, 2e-3])) * kernel.h)["value"]
    assert near_edge[1] / near_edge[0] == pytest.approx(16.0, rel=1e-2)  # W ~ (2h - r)^4


def test_rejects_bad_parameters():
    with pytest.raises(ValueError, match="dim"):
        WendlandC2(4, 1.0)
    with pytest.raises(ValueError, match="smoothing_length"):
        WendlandC2(2, 0.0)


@pytest.mark.parametrize("lattice, dim", [("hexagonal", 2), ("square", 2), ("bcc", 3), ("cubic", 3)])
def test_lattice_sums_tend_to_the_continuum(lattice, dim):
    """The lattice sums of the conduction ratio (rbcsph/sph/lattice_sums.py) approach the
    integrals, sum W V0 -> 1 and V0 sum z^2 (-W'/r) -> 1, as the support spans more sites,
    and at the 2-D default h/dr 2.2 the hexagonal ratio is 0.997 (docs/physics.md §3)."""
    sums = {ratio: lattice_conductivity(WendlandC2(dim, ratio), lattice, 1.0) for ratio in (2.2, 4.0)}
    errors = [max(abs(s["second_moment"] - 1.0), abs(s["summed_density_error"])) for s in sums.values()]
    assert errors[1] < 2e-4 and errors[1] < 0.2 * errors[0]
    if lattice == "hexagonal":
        assert sums[2.2]["conductivity_ratio"] == pytest.approx(0.99703, abs=1e-5)
