"""Transport models: constants, and tables that interpolate smooth data accurately."""

import numpy as np
import pytest

from rbcsph.fluids.transport import ConstantTransport, TabulatedTransport

# helium-gas-like power laws about 5 K (shape matters, not the exact values)
MU_5K, LAMBDA_5K = 1.28e-6, 9.6e-3  # Pa s, W/(m K)


def viscosity_law(T):
    return MU_5K * (T / 5.0) ** 0.68


def conductivity_law(T):
    return LAMBDA_5K * (T / 5.0) ** 0.72


def _samples(n):
    temperature = np.geomspace(4.0, 8.0, n)  # non-uniform: exercises the resampling
    return temperature, viscosity_law(temperature), conductivity_law(temperature)


@pytest.fixture(scope="module")
def cubic():
    return TabulatedTransport(*_samples(21))


@pytest.fixture(scope="module")
def linear():
    return TabulatedTransport(*_samples(21), interpolation="linear")


def test_constant_transport_returns_constants():
    model = ConstantTransport(viscosity=1.8e-5, conductivity=0.026)
    mu, lam = model.evaluate(np.array([[250.0, 300.0, 350.0]]))
    assert mu.shape == lam.shape == (1, 3) and mu.dtype == np.float64
    np.testing.assert_array_equal(mu, 1.8e-5)
    np.testing.assert_array_equal(lam, 0.026)
    with pytest.raises(ValueError):
        ConstantTransport(viscosity=0.0, conductivity=0.026)


def test_cubic_table_interpolates_smooth_data(cubic):
    T = np.random.default_rng(1).uniform(4.0, 8.0, 300)
    mu, lam = cubic.evaluate(T)
    np.testing.assert_allclose(mu, viscosity_law(T), rtol=2e-7)
    np.testing.assert_allclose(lam, conductivity_law(T), rtol=2e-7)
    mu_nodes, _ = cubic.evaluate(np.array([4.0, 8.0]))
    np.testing.assert_allclose(mu_nodes, viscosity_law(np.array([4.0, 8.0])), rtol=1e-14)


def test_linear_table_error_is_second_order_bound(cubic, linear):
    T = np.linspace(4.0, 8.0, 1001)
    mu, _ = linear.evaluate(T)
    error = np.abs(mu / viscosity_law(T) - 1.0).max()
    spacing = 4.0 / 20
    # relative linear error <= spacing^2/8 max |f''|/f, with |f''|/f = 0.68 * 0.32 / T^2
    bound = spacing**2 / 8.0 * 0.68 * 0.32 / 4.0**2
    assert 0.5 * bound < error < bound
    cubic_error = np.abs(cubic.evaluate(T)[0] / viscosity_law(T) - 1.0).max()
    assert cubic_error < 1e-3 * error


def test_cubic_table_stays_positive_on_steep_data():
    temperature = np.linspace(1.0, 2.0, 11)
    steep = np.where(temperature < 1.45, 1.0, 1e-4)  # a step: unlimited cubics undershoot
    model = TabulatedTransport(temperature, steep, steep[::-1])
    mu, lam = model.evaluate(np.linspace(1.0, 2.0, 2001))
    assert mu.min() >= 1e-4 * (1 - 1e-12) and lam.min() >= 1e-4 * (1 - 1e-12)
    assert mu.max() <= 1.0 + 1e-12


def test_table_range_and_validation(cubic):
    assert cubic.temperature_range == (4.0, 8.0)
    with pytest.raises(ValueError, match=r"temperature .* outside the valid range \[4, 8\]"):
        cubic.evaluate([3.9, 5.0])
    out = np.zeros((2, 2))
    cubic._transport_kernel(np.array([3.0, 9.0]), out)  # Taichi scope clamps
    np.testing.assert_allclose(out[:, 0], viscosity_law(np.array([4.0, 8.0])), rtol=1e-14)
    T, mu, lam = _samples(6)
    with pytest.raises(ValueError, match="viscosity"):
        TabulatedTransport(T, -mu, lam)
    with pytest.raises(ValueError, match="increasing"):
        TabulatedTransport(T[::-1], mu, lam)
    with pytest.raises(ValueError, match="interpolation"):
        TabulatedTransport(T, mu, lam, interpolation="spline")
