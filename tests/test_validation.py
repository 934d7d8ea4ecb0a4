"""Reduced versions of the validation studies of issue 5 (validation/*.py --quick).

Slow: each runs its cases through the CLI in fresh processes. Run them with
``pytest -m slow tests/test_validation.py`` (about 20 minutes on 2 cores). The
full studies and their numbers are in docs/validation.md.
"""

import math
import sys
from pathlib import Path

import pytest

VALIDATION = Path(__file__).resolve().parent.parent / "validation"

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def studies():
    sys.path.insert(0, str(VALIDATION))
    yield
    sys.path.remove(str(VALIDATION))


def _args(tmp_path):
    return ["--quick", "--no-figures", "--runs", str(tmp_path / "runs"), "--results", str(tmp_path / "results")]


def test_linear_theory_gives_the_classical_critical_rayleigh_number(studies):
    import linear_theory

    assert linear_theory.critical_rayleigh() == pytest.approx(1707.76, abs=0.01)
    # exchange of stabilities: sigma is real and its zero does not depend on Pr
    assert linear_theory.growth_rate(1707.76, prandtl=7.0) == pytest.approx(0.0, abs=1e-3)


def test_conduction_below_onset(studies, tmp_path):
    import conduction

    row = conduction.main(_args(tmp_path))
    # Target 1 %; at L/dr = 16 the lattice conductivity is 0.989 of the input.
    assert row["nusselt_bottom"] == pytest.approx(1.0, abs=0.015)
    assert row["nusselt_top"] == pytest.approx(1.0, abs=0.015)
    assert row["profile_max_deviation_over_dT"] < 0.005
    assert row["kinetic_energy_final"] < 1e-3 * row["kinetic_energy_max"]
    assert row["escaped_max"] == 0


def test_onset_growth_rates_bracket_the_critical_rayleigh_number(studies, tmp_path):
    import onset

    critical = onset.main(_args(tmp_path))
    ra_c = critical["24"]["critical_rayleigh"]
    assert math.isfinite(ra_c)
    # Reduced run: L/dr = 24, 20 t_ff, three Ra (the full study: -0.5 %); target 3 %.
    assert abs(ra_c / 1707.76 - 1.0) < 0.03


def test_periodic_heat_transport_at_ra_5000(studies, tmp_path):
    import heat_transport

    (row,) = heat_transport.main(_args(tmp_path))
    assert row["escaped_max"] == 0 and row["mach_max"] < 0.1
    # L/dr = 16 and 30 t_ff: convecting, within 10 % of the spectral 2.110
    assert row["nusselt_plates"] == pytest.approx(2.110, rel=0.10)


def test_square_box_at_ra_1e4_convects(studies, tmp_path):
    """L/dr = 16, 60 t_ff from random noise: one roll forms (reference Nu 2.158;
    the full study at L/dr = 24 is 2.8 % low; h/dr 2.2 is coarse at L/dr = 16,
    so the reduced run checks that the box convects and holds its particles)."""
    import square_box

    (row,) = square_box.main(_args(tmp_path))
    assert row["escaped_max"] == 0
    assert row["nusselt_plates"] > 1.5


def test_nusselt_is_resolution_independent_at_fixed_smoothing_ratio(studies, tmp_path):
    import convergence

    rows, _ = convergence.main(_args(tmp_path))  # L/dr = 16 and 24, 50 t_ff each
    coarse, fine = (r["nusselt_plates"] for r in rows)
    # Measured (docs/validation.md §5): 2.627 and 2.619 at h/dr = 2.2, i.e. not
    # resolution-limited at these L/dr, 1.2 % below 2.652; target 3 %.
    assert fine == pytest.approx(coarse, rel=0.02)
    assert fine == pytest.approx(2.652, rel=0.03)


def test_thesis_plumes_case_runs(studies, tmp_path):
    import thesis_plumes

    row = thesis_plumes.main(_args(tmp_path))
    assert row["status"] == "completed" and row["escaped_max"] == 0
    assert row["nusselt_bottom"] > 1.0


def test_closed_boxes_conduct_like_the_periodic_cell(studies, tmp_path):
    """Gamma = 1, 2, 4 at L/dr 16 from rest for 0.25 diffusion times (the full study:
    L/dr 24, one diffusion time, Nu 0.9970-0.9971 at both plates)."""
    import closed_conduction

    rows = closed_conduction.main(_args(tmp_path))
    for name, row in rows.items():
        assert row["escaped_max"] == 0, name
        for plate in ("bottom", "top"):
            assert row[f"nusselt_{plate}_final"] == pytest.approx(1.0, abs=0.005), name
            assert row["plate_flux"][f"{plate}_flatness_beyond_h"] < 0.01, name
        assert row["kinetic_energy_over_periodic_floor"] < 10.0, name


def test_lattice_conduction_is_steady_and_the_periodic_cell_is_its_lattice(studies, tmp_path):
    """The exact steady state of the conduction operator: both plates pass the same heat, the
    interior gradient is dT / L, and the periodic 3-D cell conducts at the bcc lattice's ratio
    (rbcsph.sph.lattice_sums; the cell's lattice is stretched by < 2 % to fit)."""
    import lattice_conduction

    from rbcsph.sph.kernel import WendlandC2
    from rbcsph.sph.lattice_sums import lattice_conductivity

    cells = lattice_conduction.main(_args(tmp_path))
    for name, row in cells.items():
        for state in [row["start_lattice"], row["settled"], *row.get("running", [])]:
            assert state["nusselt_top"] == pytest.approx(state["nusselt_bottom"], abs=1e-9), name
            assert state["interior_gradient"] == pytest.approx(1.0, abs=1e-4), name
    ratio = lattice_conductivity(WendlandC2(3, 2.0), "bcc", 1.0)["conductivity_ratio"]
    assert cells["periodic3d_N12"]["start_lattice"]["nusselt_bottom"] == pytest.approx(ratio, abs=3e-4)


def test_closed_boxes_convect_with_agreeing_estimators(studies, tmp_path):
    """Gamma = 2 and 4, Ra 1e4, L/dr 16, 40 t_ff from noise: rolls form, no escapes, and
    the plate and volume estimators agree within 2 % (the full study: 0.3 %)."""
    import closed_boxes

    for row in closed_boxes.main(_args(tmp_path)):
        assert row["status"] == "completed" and row["escaped_max"] == 0
        assert row["rolls"] >= 2 and row["nusselt_plates"] > 1.5
        assert row["estimator_spread"] < 0.02
