"""The SPH smoothing kernel: Wendland C2 with support 2h (docs/physics.md §1).

    W(r) = alpha_d / h^d (1 - q/2)^4 (1 + 2q),   q = r/h <= 2,
    alpha_d = 3/4, 7/(4 pi), 21/(16 pi)  for d = 1, 2, 3.

The thesis prints (1 + 4r/h) in (1.6); with its alpha_d that form integrates to
1.4 / 1.53 / 1.6 instead of 1, so the normalised (1 + 2q) is used here.
"""


import math

import numpy as np
import taichi as ti

NORMALISATION = {1: 3.0 / 4.0, 2: 7.0 / (4.0 * math.pi), 3: 21.0 / (16.0 * math.pi)}


@ti.data_oriented
class WendlandC2:
    """Wendland C2 kernel of smoothing length ``h`` in ``dim`` dimensions.

    Parameters
    ----------
    dim : int
        1, 2 or 3.
    smoothing_length : float
        h [m]; the support radius is 2h.
    """

    def __init__(self, dim: int, smoothing_length: float):
        if dim not in NORMALISATION:
            raise ValueError(f"dim must be 1, 2 or 3, got {dim}")
        if not smoothing_length > 0:
            raise ValueError(f"smoothing_length must be > 0, got {smoothing_length}")
        self.dim = dim
        self.h = float(smoothing_length)
        self.support = 2.0 * self.h
        # q = r * (1/h): a multiplication, not a division, in the vectorised pair loops
        # (division and sqrt bound their speed); differs from r/h by at most 1 ulp.
        self.inverse_h = 1.0 / self.h
        self.coefficient = NORMALISATION[dim] / self.h**dim
        self.derivative_coefficient = -5.0 * self.coefficient / (self.h * self.h)

    def __repr__(self):
        return f"WendlandC2(dim={self.dim}, h={self.h:.6g} m, support={self.support:.6g} m)"

    # Both functions are branch-free (t clamped at 0 beyond the support, where they
    # are exactly 0), so that neighbour loops calling them can be vectorised.
    @ti.func
    def value(self, r):
        """W(r) [1/m^d]; 0 for r >= 2h."""
        q = r * self.inverse_h
        t = ti.max(1.0 - 0.5 * q, 0.0)
        return self.coefficient * t * t * t * t * (1.0 + 2.0 * q)

    @ti.func
    def derivative_over_r(self, r):
        """W'(r)/r [1/m^(d+2)], finite at r = 0: -5 alpha_d/h^(d+2) (1 - q/2)^3.

        Pair terms use W'/r times the separation vector, which avoids dividing
        by r for close pairs.
        """
        q = r * self.inverse_h
        t = ti.max(1.0 - 0.5 * q, 0.0)
        return self.derivative_coefficient * t * t * t

    @ti.func
    def derivative(self, r):
        """dW/dr(r) [1/m^(d+1)], <= 0."""
        return r * self.derivative_over_r(r)

    @ti.kernel
    def _evaluate(self, r: ti.types.ndarray(), out: ti.types.ndarray()):
        for i in range(r.shape[0]):
            out[i, 0] = self.value(r[i])
            out[i, 1] = self.derivative(r[i])
            out[i, 2] = self.derivative_over_r(r[i])

    def evaluate(self, r) -> dict[str, np.ndarray]:
        """W, dW/dr and W'/r at the distances ``r`` through the Taichi functions."""
        r = np.ascontiguousarray(np.ravel(r), dtype=np.float64)
        out = np.zeros((r.size, 3), dtype=np.float64)
        self._evaluate(r, out)
        return {"value": out[:, 0], "derivative": out[:, 1], "derivative_over_r": out[:, 2]}
