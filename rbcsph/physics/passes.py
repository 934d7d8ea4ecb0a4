"""The SPH passes of one step: density and state, then the fused rates pass.

Each physical term is one pair ``ti.func`` giving particle a's side of the pair
(a, b), written symmetrically in (a, b), so that momentum and energy are conserved
to round-off without atomics (physics.md §2, §3). On the CPU the density and rates
passes visit each pair once (``CellList.for_each_pair_once``) and apply the pair function
from both sides there, writing b's side to scratch fields: the two calls share the
sqrt, W' and the reciprocals, and a pass costs about 0.75 of a gather pass, where
each particle sums over its own neighbours and every pair is evaluated twice
(docs/performance_history.md). Threads run stripes of cell layers that cannot write to the
same particle (``CellList.for_each_particle_in_stripes``). The gather form stays as
the reference (``pairs_once=False``; tests/test_pairs_once.py: equal to round-off) and
as the default on other archs.
Equation numbers refer to the thesis.
"""


from dataclasses import dataclass

import taichi as ti

from rbcsph.sph.particles import FLUID, ADIABATIC_WALL
from rbcsph.config.runtime import current_settings, serial_loops
from rbcsph.physics.side_walls import MirrorSideWalls

CONDUCTION_FORMS = ("pairwise", "two_step", "off")
SIDE_WALL_HEAT = ("mirror", "insulating")

# The branch-free rates scan is padded to a multiple of 4 candidates (zero terms past
# the support, see CellList._scan_range): LLVM's f64 vector loop there is 4 lanes wide
# and not interleaved, so a row then needs no scalar remainder (4-5 % off the pass).
# The gather density scan is not padded (padding it to its 4 x 4 loop cost 5 %); the
# pairs-once density scan is, to 4 (density pass 7.2-7.7 -> 6.7-6.8 ms at 80k; 8 and
# 16 were slower; docs/performance_history.md).
RATES_SCAN_PAD = 4
DENSITY_ONCE_SCAN_PAD = 4


@dataclass(frozen=True)
class PhysicsOptions:
    """Which terms act and with which constants.

    Attributes
    ----------
    gravity : tuple of float
        Body acceleration g [m/s^2] (e.g. (0, -9.81)).
    background_pressure : float
        p_background [Pa]; the force uses p - p_ref + p_background (physics.md §2).
    conduction : {"pairwise", "two_step", "off"}
        "pairwise" (default) is the one-step Brookshaw/Cleary-Monaghan form
        written for entropy, which damps every temperature mode; "two_step" is
        the seed's flux-then-divergence form (1.36)-(1.37). Measured on a
        square lattice at h = 1.5 dr (tests/test_checkerboard.py): the
        checkerboard mode T0 + dT (-1)^(i+j) has rate 1e-31 kappa/h^2 (zero to
        round-off) under "two_step" and is unchanged after 4 kernel diffusion
        times h^2/kappa; "pairwise" damps it at 6.46 kappa/h^2. For a long
        temperature wave (wavelength ~69 dr) "pairwise" gives 0.988 (2-D,
        hexagonal) and 0.984 (3-D, bcc) of kappa k^2, "two_step" 0.973 and
        0.951; "two_step" also costs an extra neighbour pass.
    viscosity : bool
        Central-force viscous force with factor 2(d+2) and entropy production
        with (d+2) (physics.md §3).
    pressure_force : bool
        The reversible pressure force; switched off only to test the
        dissipative operators in isolation.
    wall_min_distance : float
        Floor [m] of a fluid particle's distance to a wall surface in the wall
        image factor (see :meth:`Physics.wall_factor`); about a quarter spacing.
    reference_pressure : tuple of float
        Polynomial coefficients c_k [Pa/m^k] of a height-dependent reference
        pressure p_ref(z) = sum_k c_k z^k (z the last axis); empty: the EOS's
        constant reference pressure. See :class:`Physics`.
    particle_spacing : float
        dr [m], the reach of the two optional remedies below.
    artificial_pressure : float
        Monaghan's (2000) tensile-instability term with epsilon = this value (0 =
        off): -m_b (R_a + R_b) (W_ab / W(dr))^n W'_ab e_ab, R_a = epsilon |P_a| / rho_a^2
        where P_a < 0. Not derived from the Hamiltonian: it breaks exact energy
        conservation slightly (seed §3.4.1).
    artificial_pressure_exponent : int
        n of that term.
    lennard_jones_strength : float
        D [m^2/s^2] of the repulsive wall force D ((r0/r)^12 - (r0/r)^4) e / r on fluid
        particles within r0 of a wall particle (Monaghan 1994; seed §3.4.2);
        0 = off. A conservative pair force: its potential is in the wall energy.
    lennard_jones_radius : float
        r0 [m]; 0 means the spacing dr (Monaghan's choice).
    lennard_jones_wall_radius : float
        r0 [m] of the fluid-wall pairs; 0 means lennard_jones_radius. A wall
        barrier wider than the fluid core (helium_strong_nob needs r0 = dr at the
        walls, while r0 = dr between fluid particles freezes the flow).
    lennard_jones_fluid : bool
        Also between fluid particles (a repulsive core against pairing): pair force
        2 m_a m_b / (m_a + m_b) D (...) e / r, so momentum stays exact.
    wall_surfaces : tuple of (axis, coordinate, side)
        The wall surfaces (plates and side walls): normal axis, coordinate [m] and +1
        if the fluid lies at larger coordinates; for the surface barrier.
    surface_barrier_radius : float
        r0 [m] of a Lennard-Jones barrier on the distance d of a fluid particle to each
        wall surface, D ((r0/d)^12 - (r0/d)^4) / d along the normal (the strength D of
        lennard_jones_strength); 0 = off. Conservative (its potential is in the wall
        energy), zero for d >= r0, and unbounded as d -> 0: no particle reaches a
        surface, even where it could pass between wall particles (docs/method.md §4).
    side_wall_heat : {"mirror", "insulating"}
        Adiabatic side walls conduct as mirrors of the fluid ("mirror",
        :mod:`rbcsph.physics.side_walls`; pairwise conduction only), or their particles are
        non-conducting neighbours ("insulating"), which also cut the heat carried along
        the wall (docs/method.md §3b).
    """

    gravity: tuple = (0.0, 0.0)
    background_pressure: float = 0.0
    conduction: str = "pairwise"
    viscosity: bool = True
    pressure_force: bool = True
    wall_min_distance: float = 0.0
    reference_pressure: tuple = ()
    particle_spacing: float = 0.0
    artificial_pressure: float = 0.0
    artificial_pressure_exponent: int = 4
    lennard_jones_strength: float = 0.0
    lennard_jones_radius: float = 0.0
    lennard_jones_wall_radius: float = 0.0
    lennard_jones_fluid: bool = False
    wall_surfaces: tuple = ()
    surface_barrier_radius: float = 0.0
    side_wall_heat: str = "mirror"

    def __post_init__(self):
        if self.conduction not in CONDUCTION_FORMS:
            raise ValueError(f"conduction must be one of {CONDUCTION_FORMS}, got {self.conduction!r}")
        if self.side_wall_heat not in SIDE_WALL_HEAT:
            raise ValueError(f"side_wall_heat must be one of {SIDE_WALL_HEAT}, got {self.side_wall_heat!r}")
        if (self.artificial_pressure > 0 or self.lennard_jones_strength > 0) and not self.particle_spacing > 0:
            raise ValueError("artificial pressure and the Lennard-Jones wall need particle_spacing > 0")


@ti.data_oriented
class Physics:
    """Density summation, EOS update and rates for a :class:`ParticleSet`.

    The pressure force uses P = p - p_ref(z) + p_background with a reference
    pressure that may follow the hydrostatic profile, together with the body
    force -p_ref'(z)/rho_a along z. This is exact in the continuum and keeps the
    Hamiltonian structure: H = sum_a m_a [e(rho_a, s_a) + (p_ref(z_a) - p_bg)/rho_a]
    + potential energy gives exactly these forces. It matters for the discrete
    fluid: a particle lattice under a pressure P resists shear like a solid
    with a modulus ~ P (measured with a shear wave), and in a convection cell
    the hydrostatic pressure rho g L is ~1/(alpha dT) times the buoyancy stress
    rho U_ff^2, enough to hold a hot blob in place. Subtracting p_ref(z) leaves
    only p_background plus the dynamic pressure.
    """

    def __init__(self, particles, cells, kernel, eos, transport, options: PhysicsOptions,
                 pairs_once: bool | None = None, side_wall_planes=()):
        if len(options.gravity) != particles.dim:
            raise ValueError(f"gravity must have {particles.dim} components, got {options.gravity}")
        self.particles = particles
        self.cells = cells
        self.kernel = kernel
        self.eos = eos
        self.transport = transport
        self.options = options
        self.dim = particles.dim
        self.gravity = tuple(float(g) for g in options.gravity)
        # Shift of the pressure fed to the force (physics.md §2): constant, or the
        # hydrostatic polynomial p_ref(z).
        self.background_pressure = float(options.background_pressure)
        self.reference_polynomial = tuple(float(c) for c in options.reference_pressure) or (
            float(eos.reference_pressure),
        )
        self.viscous_factor = float(self.dim + 2)
        # Conduction through the fluid's images in the adiabatic side walls (pairwise form
        # only; the two-step form leaves them out of its flux); None without side walls.
        self.side_walls = None
        if side_wall_planes and options.side_wall_heat == "mirror" and options.conduction == "pairwise":
            self.side_walls = MirrorSideWalls(self, side_wall_planes)
        self.serial_loops = serial_loops(particles.count)  # one CPU thread or few particles: no thread-pool dispatch
        # Each pair evaluated once, both particles written (CellList.for_each_pair_once,
        # in stripes for threads); False: gather loops, each pair seen from both sides
        # (the reference the tests compare with). The default is pairs once on the CPU
        # only: the stripes are a few long serial loops, right for a few CPU threads but
        # not for a GPU's thousands (there the gather loops stay; untested on a GPU).
        if pairs_once is None:
            settings = current_settings()
            pairs_once = settings is None or settings.arch == "cpu"
        self.pairs_once = bool(pairs_once)
        # One scalar field per component of the rates accumulator (the density pass uses
        # the first two): j's side of each pair, when pairs are visited once.
        self._partner = ()
        if self.pairs_once:
            self._partner = tuple(ti.field(float, particles.storage) for _ in range(2 * self.dim + 1))
        # What the pair functions read of a particle (PairState, loaded by ``state``):
        # the loops load i's once per particle, so that it stays in registers.
        self.PairState = ti.types.struct(
            index=ti.i32, kind=ti.i32, mass=float, volume=float, pressure_term=float, viscosity=float,
            conductivity=float, temperature=float, velocity=ti.types.vector(self.dim, float),
            heat_flux=ti.types.vector(self.dim, float),
        )
        self.surface_barrier = (options.surface_barrier_radius > 0.0 and options.lennard_jones_strength > 0.0
                                and len(options.wall_surfaces) > 0)
        self.lennard_jones_radius = float(options.lennard_jones_radius or options.particle_spacing)
        self.lennard_jones_wall_radius = float(options.lennard_jones_wall_radius or self.lennard_jones_radius)
        # 1/W(dr) of the artificial pressure, so that its pair term multiplies.
        self.inverse_spacing_kernel = 0.0
        if options.artificial_pressure > 0.0:
            self.inverse_spacing_kernel = 1.0 / float(kernel.evaluate([options.particle_spacing])["value"][0])

    @ti.func
    def pressure_shift(self, x):
        """p_background - p_ref(z) at position x."""
        z = x[self.dim - 1]
        reference = 0.0
        for k in ti.static(range(len(self.reference_polynomial) - 1, -1, -1)):
            reference = reference * z + self.reference_polynomial[k]
        return self.background_pressure - reference

    @ti.func
    def reference_gradient(self, x):
        """dp_ref/dz at position x."""
        z = x[self.dim - 1]
        gradient = 0.0
        for k in ti.static(range(len(self.reference_polynomial) - 1, 0, -1)):
            gradient = gradient * z + k * self.reference_polynomial[k]
        return gradient

    @ti.func
    def state(self, i):
        """Particle i's PairState (the ``load`` of the pair loops); what a pair
        function does not use is never loaded (LLVM drops the dead loads)."""
        p = self.particles
        return self.PairState(index=i, kind=p.kind[i], mass=p.mass[i], volume=p.volume[i],
                              pressure_term=p.pressure_term[i], viscosity=p.viscosity[i],
                              conductivity=p.conductivity[i], temperature=p.temperature[i],
                              velocity=p.velocity_predicted[i], heat_flux=p.heat_flux[i])  # fmt: skip

    # -- density (1.21) and equation of state ------------------------------------------
    @ti.func
    def density_pair(self, a, b, r_ab, r2, acc: ti.template()):
        """Branch-free, for every stencil candidate: W is 0 beyond the support."""
        acc[0] += b.mass * self.kernel.value(ti.sqrt(r2))
        near_wall = b.kind != FLUID and r2 < self.cells.support * self.cells.support
        acc[1] += ti.select(near_wall, 1.0, 0.0)

    def update_density_and_state(self) -> None:
        """rho_a = sum_b m_b W_ab over fluid and wall neighbours (1.21), then
        p, T, c from the EOS and mu, lambda from the transport model. Wall
        particles keep the density, pressure and temperature they were given.
        Also counts each fluid particle's wall neighbours (for :meth:`update_rates`)."""
        self._run_pass(self._density_stripes, self._density_gather)

    def _run_pass(self, stripes, gather) -> None:
        """A pass pairs once (its stripe phases, which finish each particle once its
        sums are complete) or by gather. One launch per stripe phase: the phase is an
        argument, so that the pair code is compiled once (a static loop over the phases
        compiled it twice: first step 7.5 s cold at 80k in 2-D, 9.9 s in 3-D)."""
        if self.pairs_once:
            for phase in range(self.cells.phases):
                stripes(phase)
        else:
            gather()

    @ti.kernel
    def _density_gather(self):
        p = self.particles
        ti.loop_config(serialize=self.serial_loops)
        for i in range(p.count):
            acc = ti.Vector([0.0, 0.0])
            if p.kind[i] == FLUID:
                self.cells.for_each_candidate(i, p.position, self.density_pair, acc, 1, self.state)
            self._finish_density(i, acc[0], acc[1])

    @ti.kernel
    def _density_stripes(self, phase: ti.i32):
        # The sums are zero here: fields start at zero and _density_from_sums clears
        # what it reads. Wall particles visit their pairs too: a fluid-wall pair may
        # be theirs to visit.
        self.cells.for_each_particle_in_stripes(self._density_once, self._density_from_sums,
                                                ti.static(self._partner[:2]), phase)

    @ti.func
    def _density_from_sums(self, i, sums: ti.template()):
        # Writes only what density_pair does not read (the stripes' finish).
        self._finish_density(i, sums[0][i], sums[1][i])
        for k in ti.static(range(2)):
            sums[k][i] = 0.0

    @ti.func
    def _density_once(self, i, stencil, sums: ti.template()):
        acc = ti.Vector([0.0, 0.0])
        a = self.state(i)
        self.density_pair(a, a, ti.Vector.zero(float, self.dim), 0.0, acc)  # the self term
        self.cells.for_each_pair_once(i, stencil, self.particles.position, self.density_pair, acc, sums, True,
                                      DENSITY_ONCE_SCAN_PAD, self.state)
        for k in ti.static(range(2)):
            sums[k][i] = sums[k][i] + acc[k]  # not +=: no atomic (stripes)

    @ti.func
    def _finish_density(self, i, rho, wall_count):
        """The EOS and transport update of a fluid particle from its summed density, and
        every particle's per-particle pair factors."""
        p = self.particles
        if p.kind[i] == FLUID:
            p.wall_neighbours[i] = ti.cast(wall_count, ti.i32)
            s = p.entropy_predicted[i] / p.mass[i]
            temperature = self.eos.temperature(rho, s)
            p.density[i] = rho
            p.pressure[i] = self.eos.pressure(rho, s)
            p.temperature[i] = temperature
            p.sound_speed[i] = ti.sqrt(ti.max(self.eos.sound_speed_sq(rho, s), 0.0))
            p.viscosity[i] = self.transport.viscosity(temperature)
            p.conductivity[i] = self.transport.conductivity(temperature)
        # Per-particle factors of the pair terms, so that the pair loop divides less.
        rho_i = p.density[i]
        p.volume[i] = p.mass[i] / rho_i
        p.pressure_term[i] = (p.pressure[i] + self.pressure_shift(p.position[i])) / (rho_i * rho_i)

    # -- two-step conduction, first step: q_a = -lambda grad T (1.36) -----------------------
    @ti.func
    def heat_flux_pair(self, i, j, r_ij, r2, acc: ti.template()):
        p = self.particles
        if r2 > 0.0 and p.kind[j] != ADIABATIC_WALL:
            t_i = p.temperature[i]
            volume_j = p.volume[j]
            w = self.kernel.derivative_over_r(ti.sqrt(r2))
            acc -= volume_j * (t_i - t_i * t_i / p.temperature[j]) * w * r_ij

    @ti.kernel
    def update_heat_flux(self):
        p = self.particles
        ti.loop_config(serialize=self.serial_loops)
        for i in range(p.count):
            flux = ti.Vector.zero(float, self.dim)
            if p.kind[i] != ADIABATIC_WALL:
                self.cells.for_each_neighbour(i, p.position, self.heat_flux_pair, flux)
            p.heat_flux[i] = p.conductivity[i] * flux

    # -- rates: pressure force, viscosity, conduction, in one pass ------------------------------
    @ti.func
    def wall_factor(self, fluid, wall):
        """beta = 1 + d_w / d_f for a fluid-wall pair, 1 for a wall without image.

        The wall particle at depth d_w behind the wall surface stands in for the
        image of the fluid particle at distance d_f in front of it: an image
        velocity -(d_w/d_f) v_f (no slip at the surface) and, on a plate, an image
        temperature T_w - (d_w/d_f)(T_f - T_w). Differences across the pair are then
        beta (v_f - 0) and beta (T_f - T_w), exact for a linear profile through the
        surface. With the plain wall value (beta = 1) the plate passes only about
        half the conductive flux of a linear profile (measured: Nu = 0.50 in the
        conduction state) and the wall slips.
        """
        p = self.particles
        beta = 1.0
        side = p.wall_side[wall]
        if side != 0.0:
            axis = p.wall_axis[wall]
            depth, distance = 0.0, 0.0
            for d in ti.static(range(self.dim)):
                if axis == d:
                    depth = side * (p.wall_surface[wall] - p.position[wall][d])
                    distance = side * (p.position[fluid][d] - p.wall_surface[wall])
            beta = 1.0 + ti.max(depth, 0.0) / ti.max(distance, self.options.wall_min_distance)
        return beta

    @ti.func
    def rates_pair(self, a, b, r_ab, r2, acc: ti.template()):
        """acc[:dim] += dv_a/dt contributions [m/s^2], acc[dim] += T_a dS_a/dt [W];
        a, b PairStates of any kinds, b within the support."""
        fluid_a = a.kind == FLUID
        fluid_b = b.kind == FLUID
        if r2 > 0.0 and (fluid_a or fluid_b):
            w = self.kernel.derivative_over_r(ti.sqrt(r2))  # W'_ab / r_ab <= 0
            self._rates_terms(a, b, r_ab, r2, w, fluid_a, fluid_b, acc, True)

    @ti.func
    def fluid_rates_pair(self, a, b, r_ab, r2, acc: ti.template()):
        """rates_pair for a fluid particle without wall neighbours, branch-free for
        every stencil candidate (for_each_candidate): every term carries W', which
        is 0 beyond the support and set to 0 for r2 == 0 as rates_pair skips it."""
        w = ti.select(r2 > 0.0, self.kernel.derivative_over_r(ti.sqrt(r2)), 0.0)
        self._rates_terms(a, b, r_ab, r2, w, True, True, acc, False)

    @ti.func
    def _rates_terms(self, a, b, r_ab, r2, w, fluid_a, fluid_b, acc: ti.template(), walls: ti.template()):
        """The pair terms of the rates; ``walls`` (static) False drops every wall branch."""
        beta = 1.0  # wall image factor, symmetric in the pair
        if ti.static(walls):
            if not fluid_b:
                beta = self.wall_factor(a.index, b.index)
            elif not fluid_a:
                beta = self.wall_factor(b.index, a.index)
        # Entropic pressure force (1.32) per unit mass: -m_b (P_a/rho_a^2 + P_b/rho_b^2) W' e_ab.
        force = ti.Vector.zero(float, self.dim)
        if ti.static(self.options.pressure_force):
            force = -b.mass * (a.pressure_term + b.pressure_term) * w * r_ab
        if ti.static(self.options.artificial_pressure > 0.0):
            force += self.artificial_pressure_pair(a, b, r_ab, r2, w)
        inv_r2, inv_lambda_sum = self._pair_reciprocals(a, b, r2)
        if ti.static(walls and self.options.lennard_jones_strength > 0.0):
            if fluid_a and not fluid_b:
                force += self.lennard_jones_pair(r_ab, r2, inv_r2, self.lennard_jones_wall_radius)
        if ti.static(self.options.lennard_jones_strength > 0.0 and self.options.lennard_jones_fluid):
            if fluid_a and fluid_b:
                force += self.fluid_pair_weight(a, b) * self.lennard_jones_pair(r_ab, r2, inv_r2,
                                                                                self.lennard_jones_radius)
        heat = 0.0
        if ti.static(self.options.viscosity):
            force_v, heat_v = self.viscous_pair(a, b, r_ab, inv_r2, w, beta, walls)
            for d in ti.static(range(self.dim)):
                acc[self.dim + 1 + d] += force_v[d]
            if ti.static(walls):
                if fluid_a:
                    heat += heat_v
            else:
                heat += heat_v
        if ti.static(self.options.conduction == "pairwise"):
            heat += beta * self.conduction_pair(a, b, w, inv_lambda_sum)
        if ti.static(self.options.conduction == "two_step"):
            conducting = True
            if ti.static(walls):
                conducting = a.kind != ADIABATIC_WALL and b.kind != ADIABATIC_WALL
            if conducting:
                heat -= a.volume * b.volume * (a.heat_flux + b.heat_flux).dot(r_ab) * w
        for d in ti.static(range(self.dim)):
            acc[d] += force[d]
        acc[self.dim] += heat

    @ti.func
    def _pair_reciprocals(self, a, b, r2):
        """1/r^2 and 1/(lambda_a + lambda_b) from one division (division and sqrt
        bound the vectorised rates loop); a zero r2 or lambda sum stands in as 1
        (the terms are 0 there)."""
        r2_safe = ti.select(r2 > 0.0, r2, 1.0)
        lambda_sum = 1.0
        if ti.static(self.options.conduction == "pairwise"):
            lambda_sum = a.conductivity + b.conductivity
            lambda_sum = ti.select(lambda_sum > 0.0, lambda_sum, 1.0)
        inverse = 1.0 / (r2_safe * lambda_sum)
        return lambda_sum * inverse, r2_safe * inverse

    @ti.func
    def artificial_pressure_pair(self, a, b, r_ab, r2, w):
        """Monaghan (2000) anti-clumping term, acting only where P < 0."""
        epsilon = self.options.artificial_pressure
        repulsion = epsilon * (ti.max(-a.pressure_term, 0.0) + ti.max(-b.pressure_term, 0.0))
        f = self.kernel.value(ti.sqrt(r2)) * self.inverse_spacing_kernel
        return -b.mass * repulsion * f ** self.options.artificial_pressure_exponent * w * r_ab

    @ti.func
    def fluid_pair_weight(self, a, b):
        """2 m_b / (m_a + m_b): per unit mass of a, a force symmetric in the pair."""
        return 2.0 * b.mass / (a.mass + b.mass)

    @ti.func
    def lennard_jones_potential(self, r2, r0):
        """phi(r) = D ((r0/r)^12 / 12 - (r0/r)^4 / 4 + 1/6) [m^2/s^2], zero at and beyond r0
        (the fluid core's or the wall barrier's radius)."""
        phi = 0.0
        if r2 < r0 * r0 and r2 > 0.0:
            ratio4 = (r0 * r0 / r2) ** 2
            phi = self.options.lennard_jones_strength * (ratio4 * ratio4 * ratio4 / 12.0 - ratio4 / 4.0 + 1.0 / 6.0)
        return phi

    @ti.func
    def lennard_jones_pair(self, r_ij, r2, inv_r2, r0):
        """D ((r0/r)^12 - (r0/r)^4) r_ij / r^2 within r0 (repulsive only); ``inv_r2``
        is 1/r^2 (any finite value where r2 = 0, the self pair of the branch-free loop)."""
        ratio2 = r0 * r0 * inv_r2
        ratio4 = ratio2 * ratio2
        strength = self.options.lennard_jones_strength * (ratio4 * ratio4 * ratio4 - ratio4) * inv_r2
        return ti.select((r2 > 0.0) & (r2 < r0 * r0), strength, 0.0) * r_ij

    @ti.func
    def viscous_pair(self, a, b, r_ab, inv_r2, w, beta, walls: ti.template()):
        """Central-force viscosity (Espanol-Revenga; physics.md §3).

        F_a = 2(d+2) mu V_a V_b ((v_a - v_b).e) e W'/r, and the heat
        T_a dS_a/dt = -(d+2) mu V_a V_b ((v_a - v_b).e)^2 W'/r >= 0 given to each
        fluid particle of the pair: v . F + T dS/dt cancels pair by pair. Against a
        wall the relative velocity is beta v_a (image velocity, see wall_factor) and
        the fluid particle takes the whole dissipated power -v_a . F_a >= 0, so that
        energy stays exact with fixed walls.
        """
        mu = 0.5 * (a.viscosity + b.viscosity)
        v_ab = beta * (a.velocity - b.velocity)
        projection = v_ab.dot(r_ab)
        # common = (d+2) mu V_b (v_ab . r) W'/r^3: F_a / m_a = (V_a / m_a) 2 common r_ab.
        common = self.viscous_factor * mu * b.volume * projection * w * inv_r2
        heat = -common * a.volume * projection
        if ti.static(walls):
            if b.kind != FLUID:
                heat = -2.0 * common * a.volume * a.velocity.dot(r_ab)
        # Without the factor V_a / m_a, the same for every j: update_rates applies it
        # after the loop (written in the pair, LLVM re-associates it into a division per pair).
        return (2.0 * common) * r_ab, heat

    @ti.func
    def conduction_pair(self, a, b, w, inv_lambda_sum):
        """One-step Fourier conduction: T_a dS_a/dt = sum_b 2 lambda_ab V_a V_b (T_a - T_b) W'/r,
        lambda_ab the harmonic mean (physics.md §3); the caller multiplies by the wall
        image factor. Zero against adiabatic walls (lambda = 0)."""
        lambda_ab = 2.0 * a.conductivity * b.conductivity * inv_lambda_sum
        return 2.0 * lambda_ab * a.volume * b.volume * (a.temperature - b.temperature) * w

    def update_rates(self) -> None:
        """dv_a/dt (fluid) and dS_a/dt (fluid and plates) from the current state."""
        self._run_pass(self._rates_stripes, self._rates_gather)

    @ti.kernel
    def _rates_gather(self):
        p = self.particles
        ti.loop_config(serialize=self.serial_loops)
        for i in range(p.count):
            # acc: [pressure and other forces per unit mass (dim), T dS/dt, viscous force x m_a / V_a (dim)]
            acc = ti.Vector.zero(float, 2 * self.dim + 1)
            # Most fluid particles see no wall: the vectorisable loop (needs the
            # wall counts of update_density_and_state, which always runs first).
            if p.kind[i] == FLUID and p.wall_neighbours[i] == 0:
                self.cells.for_each_candidate(i, p.position, self.fluid_rates_pair, acc, RATES_SCAN_PAD, self.state)
            else:
                self.cells.for_each_neighbour(i, p.position, self.rates_pair, acc, self.state)
            self._finish_rates(i, acc)

    @ti.kernel
    def _rates_stripes(self, phase: ti.i32):
        self.cells.for_each_particle_in_stripes(self._rates_once, self._rates_from_sums, ti.static(self._partner),
                                                phase)  # sums zero here

    @ti.func
    def _rates_from_sums(self, i, sums: ti.template()):
        # Writes only what the rates pairs do not read (the stripes' finish).
        acc = ti.Vector.zero(float, 2 * self.dim + 1)
        for k in ti.static(range(2 * self.dim + 1)):
            acc[k] = sums[k][i]
            sums[k][i] = 0.0
        self._finish_rates(i, acc)

    @ti.func
    def _rates_once(self, i, stencil, sums: ti.template()):
        p = self.particles
        acc = ti.Vector.zero(float, 2 * self.dim + 1)
        # A fluid particle without wall neighbours: all its pairs are fluid-fluid, the
        # branch-free form (needs the wall counts of update_density_and_state).
        if p.kind[i] == FLUID and p.wall_neighbours[i] == 0:
            self.cells.for_each_pair_once(i, stencil, p.position, self.fluid_rates_pair, acc, sums, True, RATES_SCAN_PAD,
                                          self.state)
        else:
            self.cells.for_each_pair_once(i, stencil, p.position, self.rates_pair, acc, sums, False, 1, self.state)
        for k in ti.static(range(2 * self.dim + 1)):
            sums[k][i] = sums[k][i] + acc[k]  # not +=: no atomic (stripes)

    @ti.func
    def _finish_rates(self, i, acc):
        p = self.particles
        acceleration = ti.Vector.zero(float, self.dim)
        if p.kind[i] == FLUID:
            viscous_scale = p.volume[i] / p.mass[i]
            for d in ti.static(range(self.dim)):
                acceleration[d] = acc[d] + viscous_scale * acc[self.dim + 1 + d] + self.gravity[d]
            if ti.static(len(self.reference_polynomial) > 1):
                acceleration[self.dim - 1] -= self.reference_gradient(p.position[i]) / p.density[i]
            if ti.static(self.surface_barrier):
                acceleration += self.surface_barrier_force(p.position[i])
        p.acceleration[i] = acceleration
        p.entropy_rate[i] = acc[self.dim] / p.temperature[i]

    @ti.func
    def _surface_distance(self, x, plane: ti.template()):
        """Distance [m] of x from a wall surface on the fluid's side (floored above 0)."""
        axis, coordinate, side = ti.static(plane)
        return ti.max(side * (x[axis] - coordinate), 1e-3 * self.options.surface_barrier_radius)

    @ti.func
    def surface_barrier_force(self, x):
        """Acceleration [m/s^2] of the surface barrier (PhysicsOptions.surface_barrier_radius)."""
        force = ti.Vector.zero(float, self.dim)
        r0 = self.options.surface_barrier_radius
        for plane in ti.static(self.options.wall_surfaces):
            axis, _, side = ti.static(plane)
            d = self._surface_distance(x, plane)
            if d < r0:
                ratio4 = (r0 / d) ** 4
                force[axis] += side * self.options.lennard_jones_strength * (ratio4 * ratio4 * ratio4 - ratio4) / d
        return force

    @ti.func
    def surface_barrier_potential(self, x):
        """Its potential [m^2/s^2], D ((r0/d)^12/12 - (r0/d)^4/4 + 1/6) within r0 of each surface."""
        phi = 0.0
        for plane in ti.static(self.options.wall_surfaces):
            phi += self.lennard_jones_potential(self._surface_distance(x, plane) ** 2,
                                                self.options.surface_barrier_radius)
        return phi

    def compute(self) -> None:
        """Density and state, then rates; the particles must be in cell order."""
        self.update_density_and_state()
        if self.options.conduction == "two_step":
            self.update_heat_flux()
        self.update_rates()
        if self.side_walls is not None:
            self.side_walls.conduct()

    # -- particle order (clumping diagnostic) ----------------------------------------------
    @ti.func
    def closest_pair(self, i, j, r_ij, r2, acc: ti.template()):
        if r2 > 0.0:
            acc[0] = ti.min(acc[0], r2)

    @ti.kernel
    def _closest_pair_distance(self) -> float:
        p = self.particles
        closest = 1e300
        ti.loop_config(serialize=self.serial_loops)
        for i in range(p.count):
            if p.kind[i] == FLUID:
                acc = ti.Vector([1e300])
                self.cells.for_each_neighbour(i, p.position, self.closest_pair, acc)
                ti.atomic_min(closest, acc[0])  # exact and order independent
        return ti.sqrt(closest)

    def closest_pair_distance(self) -> float:
        """Smallest distance [m] from a fluid particle to any other particle within
        the kernel support (inf if none); particles in cell order. Pairing
        (tensile instability) shows as values far below the spacing."""
        return float(self._closest_pair_distance())

    # -- energy bookkeeping -------------------------------------------------------------
    @ti.func
    def wall_potential_pair(self, a, b, r_ab, r2, acc: ti.template()):
        if b.kind != FLUID:
            acc[0] += b.mass * b.pressure_term * self.kernel.value(ti.sqrt(r2))
            if ti.static(self.options.lennard_jones_strength > 0.0):
                acc[0] += self.lennard_jones_potential(r2, self.lennard_jones_wall_radius)
        if ti.static(self.options.lennard_jones_strength > 0.0 and self.options.lennard_jones_fluid):
            if b.kind == FLUID:  # half of the fluid pair's potential to each (a is fluid)
                phi = self.lennard_jones_potential(r2, self.lennard_jones_radius)
                acc[0] += 0.5 * self.fluid_pair_weight(a, b) * phi

    @ti.kernel
    def _energy_terms(self, out: ti.types.ndarray()):
        p = self.particles
        ti.loop_config(serialize=self.serial_loops)
        for i in range(p.count):
            for k in ti.static(range(4)):
                out[i, k] = 0.0
            if p.kind[i] == FLUID:
                m = p.mass[i]
                rho = p.density[i]
                acc = ti.Vector([0.0])
                self.cells.for_each_neighbour(i, p.position, self.wall_potential_pair, acc, self.state)
                out[i, 0] = 0.5 * m * p.velocity[i].norm_sqr()
                # e - (p_bg - p_ref)/rho: the energy whose rho-derivative is P/rho^2.
                out[i, 1] = m * (self.eos.energy(rho, p.entropy[i] / m) - self.pressure_shift(p.position[i]) / rho)
                height_energy = 0.0
                for d in ti.static(range(self.dim)):
                    height_energy -= self.gravity[d] * p.position[i][d]
                out[i, 2] = m * height_energy
                out[i, 3] = m * acc[0]
                if ti.static(self.surface_barrier):
                    out[i, 3] += m * self.surface_barrier_potential(p.position[i])

    def energy_terms(self):
        """Per-particle kinetic, internal (shifted), gravitational and wall-pair energy [J].

        Their sum over all particles is the Hamiltonian that the reversible part
        conserves: fixed walls with fixed P_w/rho_w^2 act as the pair potential
        m_a m_w (P_w/rho_w^2) W_aw. Needs the current density (call after compute()).
        """
        import numpy as np

        out = np.zeros((self.particles.count, 4), dtype=np.float64)
        self._energy_terms(out)
        return out
