"""The conduction Nusselt number of the solver's own operator, solved exactly.

Below onset and at rest, the pairwise conduction (docs/physics.md §3) with the plates'
image factor beta (docs/method.md §3) and the mirror side walls (docs/method.md §3b) is a
linear operator on the fluid temperatures of a fixed particle arrangement. Its steady state
with the plates at T_hot and T_cold is one sparse linear solve, and the plates' heat of that
state over lambda dT / L is the conduction Nu that a run of those particles tends to. This
study solves it for the closed boxes and periodic cells of validation/closed_conduction.py,
on three arrangements each:

- the start lattice (the arrangement that rbcsph.sph.lattice_sums describes in the bulk);
- the settled hydrostatic state a run starts from;
- for the cube, the state after a part of a diffusion time of the conduction run itself.

A measured plate Nu that differs from the start lattice's is then a change of the particle
arrangement (or heat carried by motion), not a heat path the estimator misses. The volumes,
conductivities and wall data are those of the solver after Solver.refresh (a gather of the
same pairs it conducts over, cKDTree here), so the result is the operator's to round-off.

    python validation/lattice_conduction.py [--quick]
"""

from __future__ import annotations

import time

import common
import numpy as np

from closed_conduction import BOXES, CASE, RAYLEIGH

#: Diffusion times of the conduction run after which the cube's arrangement is solved again.
CUBE_RUN_FRACTIONS = (0.1, 0.25)


def operator_nusselt(sim) -> dict:
    """Plate Nu (bottom, top) of the exact steady conduction state of ``sim``'s particles, and
    the interior temperature gradient over dT / L (fluid in the middle 60 % of the height)."""
    import scipy.sparse
    import scipy.sparse.linalg
    from scipy.spatial import cKDTree

    from rbcsph.sph.particles import FLUID

    s = sim.solver
    s.refresh()  # volumes, conductivities and temperatures of this arrangement
    p, physics, geometry, d = s.particles, s.physics, sim.geometry, sim.description
    x, kind = p.get("position"), p.get("kind")
    volume, conductivity = p.get("volume"), p.get("conductivity")
    side, axis, surface = p.get("wall_side"), p.get("wall_axis").astype(int), p.get("wall_surface")
    support, dim = float(physics.kernel.support), x.shape[1]
    fluid, conducting = kind == FLUID, conductivity > 0.0
    fluid_index = np.flatnonzero(fluid)

    def beta(f, w):
        """The plate image factor of fluid f and wall w (pair_terms.wall_factor); 1 for fluid w."""
        depth = side[w] * (surface[w] - x[w, axis[w]])
        distance = side[w] * (x[f, axis[w]] - surface[w])
        factor = 1.0 + np.maximum(depth, 0.0) / np.maximum(distance, physics.options.wall_min_distance)
        return np.where(fluid[w] | (side[w] == 0.0), 1.0, factor)

    def pair_coefficients(a, b, r):
        """2 lambda_ab V_a V_b (-W'/r) beta: the heat a receives per kelvin of T_b - T_a."""
        harmonic = 2.0 * conductivity[a] * conductivity[b] / (conductivity[a] + conductivity[b])
        return 2.0 * harmonic * volume[a] * volume[b] * -physics.kernel.evaluate(r)["derivative_over_r"] * beta(a, b)

    def neighbours(points, frame, boxsize=None):
        """(a, b, |frame_a - points_b|) for fluid a (at ``frame``) and conducting b (at ``points``)
        closer than the support; ``boxsize`` wraps the periodic axes (minimum image)."""
        tree = cKDTree(points, boxsize=boxsize)
        a, b = [], []
        for i, found in zip(fluid_index, tree.query_ball_point(frame[fluid_index], support)):
            found = np.asarray(found, dtype=int)
            found = found[conducting[found]]
            a.append(np.full(found.size, i))
            b.append(found)
        a, b = np.concatenate(a), np.concatenate(b)
        separation = frame[a] - points[b]
        if boxsize is not None:
            separation[:, :-1] -= boxsize[:-1] * np.round(separation[:, :-1] / boxsize[:-1])
        r = np.linalg.norm(separation, axis=1)
        keep = r > 0.0
        return a[keep], b[keep], r[keep]

    if d.periodic:
        boxsize = np.array([*geometry.widths, 1e6 * geometry.height])
        shifted = np.mod(x - x.min(axis=0) + 1.0, boxsize)
        direct = neighbours(shifted, shifted, boxsize)
    else:
        direct = neighbours(x, x)
    pairs = [direct]
    walls = physics.side_walls
    for combination in (walls.images if walls is not None else ()):
        image = x.copy()
        for k in combination:
            wall_axis, coordinate = walls.planes[k]
            image[:, wall_axis] = 2.0 * coordinate - image[:, wall_axis]
        pairs.append(neighbours(image, x))

    plate_temperature = np.where(x[:, -1] < 0.5 * geometry.height, d.t_hot, d.t_cold)
    where = -np.ones(len(x), dtype=int)
    where[fluid_index] = np.arange(fluid_index.size)
    rows, columns, values, rhs = [], [], [], np.zeros(fluid_index.size)
    coefficients = []
    for a, b, r in pairs:
        c = pair_coefficients(a, b, r)
        coefficients.append(c)
        both = fluid[b]
        rows += [where[a], where[a][both]]
        columns += [where[a], where[b][both]]
        values += [c, -c[both]]
        np.add.at(rhs, where[a][~both], c[~both] * plate_temperature[b][~both])
    matrix = scipy.sparse.csr_matrix((np.concatenate(values), (np.concatenate(rows), np.concatenate(columns))),
                                     shape=(fluid_index.size,) * 2)  # fmt: skip
    temperature = plate_temperature.copy()
    temperature[fluid_index] = scipy.sparse.linalg.spsolve(matrix.tocsc(), rhs)

    conductive = sim.fluid.conductivity * (d.t_hot - d.t_cold) / geometry.height * np.prod(geometry.widths)
    heat = {"bottom": 0.0, "top": 0.0}
    for (a, b, _), c in zip(pairs, coefficients):
        plate = ~fluid[b]
        bottom = plate & (x[b, -1] < 0.5 * geometry.height)
        heat["bottom"] += np.sum(c[bottom] * (temperature[b][bottom] - temperature[a][bottom]))
        top = plate & ~bottom
        heat["top"] += np.sum(c[top] * (temperature[a][top] - temperature[b][top]))
    z = x[fluid_index, -1]
    middle = np.abs(z - 0.5 * geometry.height) < 0.3 * geometry.height
    slope = np.polyfit(z[middle], temperature[fluid_index][middle], 1)[0]
    return {"nusselt_bottom": heat["bottom"] / conductive, "nusselt_top": heat["top"] / conductive,
            "interior_gradient": -slope * geometry.height / (d.t_hot - d.t_cold),
            "fluid_particles": int(fluid_index.size)}  # fmt: skip


def cell(name: str, extra: dict, quick: bool) -> dict:
    """The operator's Nu of one cell on the start lattice, the settled state and (cube) later."""
    from rbcsph.build.simulation import build_simulation
    from rbcsph.config.case import load_case

    overrides = {"resolution.particles_per_height": 16 if quick else 24, "cell.sides": "walls",
                 "fluid.rayleigh": RAYLEIGH, "initial.perturbation": "none", **extra}  # fmt: skip
    case = load_case(CASE, [f"{key}={common._toml_value(value)}" for key, value in overrides.items()])
    row = {"overrides": overrides, "start_lattice": operator_nusselt(build_simulation(case, write=False,
                                                                                      initialise=False))}
    settled = build_simulation(case, write=False)
    row["settled"] = operator_nusselt(settled)
    if name.startswith("cube"):
        diffusion_time = settled.geometry.height**2 / settled.fluid.diffusivity
        row["running"] = []
        for fraction in CUBE_RUN_FRACTIONS[:1] if quick else CUBE_RUN_FRACTIONS:
            settled.solver.run(until=fraction * diffusion_time)
            row["running"].append({"diffusion_times": fraction, **operator_nusselt(settled)})
    print(f"  {name}: start lattice {row['start_lattice']['nusselt_bottom']:.5f}, "
          f"settled {row['settled']['nusselt_bottom']:.5f}"
          + "".join(f", after {r['diffusion_times']} {r['nusselt_bottom']:.5f}" for r in row.get("running", [])))
    return row


def main(argv=None) -> dict:
    args = common.parser(__doc__.splitlines()[0]).parse_args(argv)
    from rbcsph.config.runtime import init_taichi

    init_taichi(arch="cpu", precision="f64", threads=args.threads)
    started = time.perf_counter()
    cells = {name: cell(name, extra, args.quick) for name, extra in BOXES.items()}
    measured = common.RESULTS / "closed_conduction.json"
    common.write_results(args.results / "lattice_conduction.json",
                         {"study": "lattice_conduction", "quick": args.quick, "cells": cells,
                          "measured_in": str(measured.relative_to(common.ROOT)),
                          "study_wall_seconds": time.perf_counter() - started})  # fmt: skip
    return cells


if __name__ == "__main__":
    main()
