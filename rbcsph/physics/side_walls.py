"""Adiabatic side walls conduct as mirrors of the fluid (docs/method.md §3b).

Non-conducting side-wall particles would be missing neighbours for the heat carried
*along* the wall. Instead the fluid beyond the wall is the mirror image of the fluid
before it (zero normal gradient): every fluid-fluid and fluid-plate pair (a, b) near a
wall also conducts through the image b' of b in the wall (in both walls near a vertical
edge in 3-D),

    T_a dS_a/dt += 2 beta lambda_ab V_a V_b (T_a - T_b) W'(|x_a - x_b'|) / |x_a - x_b'|,

with beta the plate image factor (1 for fluid pairs). Since |x_a - x_b'| = |x_b - x_a'|,
b receives what a gives: energy is exact pair by pair and no heat crosses the wall.
An image within the support is always also a direct neighbour (|x_a - x_b'| >=
|x_a - x_b| on the same side), so one gather finds them all. The plate particles under
a side wall, not mirror images of the plate under the fluid, conduct nothing (the
solver sets their lambda to 0). Pairwise conduction only; opposite side walls must be
more than two supports apart.
"""

import taichi as ti

from rbcsph.sph.particles import FLUID
from rbcsph.config.runtime import serial_loops


@ti.data_oriented
class MirrorSideWalls:
    """Conduction through the images of the fluid and the plates in the adiabatic side walls.

    Parameters
    ----------
    physics : rbcsph.physics.passes.Physics
        Its particles, cell list, kernel and plate image factor.
    planes : sequence of (axis, coordinate)
        The side-wall surfaces: the wall normal's axis and the surface's coordinate [m],
        at most one per side of each horizontal axis.
    """

    def __init__(self, physics, planes):
        self.physics = physics
        self.particles = physics.particles
        self.cells = physics.cells
        self.kernel = physics.kernel
        self.dim = self.particles.dim
        self.planes = tuple((int(axis), float(coordinate)) for axis, coordinate in planes)
        if not self.planes:
            raise ValueError("MirrorSideWalls needs at least one side-wall plane")
        # Image combinations: each plane alone, and pairs of planes on different axes (edges).
        combinations = [(k,) for k in range(len(self.planes))]
        combinations += [(k, m) for k in range(len(self.planes)) for m in range(k + 1, len(self.planes))
                         if self.planes[k][0] != self.planes[m][0]]  # fmt: skip
        self.images = tuple(combinations)
        self.support = float(self.kernel.support)
        self.serial_loops = serial_loops(self.particles.count)

    @ti.func
    def _mirrored(self, x, image: ti.template()):
        """x reflected in every plane of ``image`` (a static tuple of plane indices)."""
        y = x
        for k in ti.static(image):
            axis, coordinate = ti.static(self.planes[k])
            y[axis] = 2.0 * coordinate - y[axis]
        return y

    @ti.func
    def _within_reach(self, x, image: ti.template()):
        """Whether x is within a support of every plane of ``image``: only then can an
        image in them be within the support."""
        near = True
        for k in ti.static(image):
            axis, coordinate = ti.static(self.planes[k])
            near = near and ti.abs(x[axis] - coordinate) < self.support
        return near

    @ti.func
    def _image_pair(self, a, b, r_ab, r2, acc: ti.template()):
        """Heat to a from the images of b (PairStates), for a fluid-fluid or fluid-plate pair:
        the pairwise conduction term of Physics at the image distance."""
        fluid_a, fluid_b = a.kind == FLUID, b.kind == FLUID
        if (fluid_a or fluid_b) and a.conductivity > 0.0 and b.conductivity > 0.0:
            beta = 1.0  # the plate's image factor depends on heights only: the same for the images
            if not fluid_b:
                beta = self.physics.wall_factor(a.index, b.index)
            elif not fluid_a:
                beta = self.physics.wall_factor(b.index, a.index)
            inverse_lambda_sum = 1.0 / (a.conductivity + b.conductivity)
            xa = self.particles.position[a.index]
            xb = xa - r_ab  # x_b as seen from a
            for image in ti.static(self.images):
                if self._within_reach(xa, image):
                    r_image = (xa - self._mirrored(xb, image)).norm()
                    if r_image < self.support and r_image > 0.0:
                        w = self.kernel.derivative_over_r(r_image)
                        acc[0] += beta * self.physics.conduction_pair(a, b, w, inverse_lambda_sum)

    @ti.kernel
    def conduct(self):
        """Add the image pairs' heat to the entropy rates of the fluid and the plates
        (after the rates pass)."""
        self.conduct_loops()

    @ti.func
    def conduct_loops(self):
        p = self.particles
        ti.loop_config(serialize=self.serial_loops)
        for i in range(p.count):
            if p.conductivity[i] > 0.0:  # fluid and the plates under the fluid
                near = False
                for image in ti.static(self.images[: len(self.planes)]):
                    near = near or self._within_reach(p.position[i], image)
                if near:
                    acc = ti.Vector([0.0])
                    self.cells.for_each_neighbour(i, p.position, self._image_pair, acc, self.physics.state)
                    p.entropy_rate[i] += acc[0] / p.temperature[i]
