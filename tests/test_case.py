"""Case-file loader: defaults, one-line errors, overrides, round trip (no Taichi)."""

import copy
import math

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rbcsph.config.case import Case, CaseError, case_from_dict, load_case, write_resolved

MINIMAL = {
    "dim": 2,
    "cell": {"aspect_ratio": 2.0, "sides": "periodic"},
    "resolution": {"particles_per_height": 64},
    "plates": {"t_hot": 301.0, "t_cold": 299.0},
    "fluid": {"eos": "linear", "expansion": 2e-3, "rayleigh": 1e4, "prandtl": 0.71},
    "run": {"t_end": 50.0, "seed": 1},
}
REQUIRED = ["dim", "cell", "cell.aspect_ratio", "cell.sides", "resolution", "resolution.particles_per_height",
            "plates", "plates.t_hot", "plates.t_cold", "fluid", "fluid.eos", "fluid.expansion", "run",
            "run.t_end", "run.seed"]


def case_dict(**changes):
    """MINIMAL with dotted-key changes; a value of None deletes the key."""
    data = copy.deepcopy(MINIMAL)
    for dotted, value in changes.items():
        *parents, last = dotted.split("__")
        node = data
        for p in parents:
            node = node.setdefault(p, {})
        if value is None:
            node.pop(last, None)
        else:
            node[last] = value
    return data


def write(tmp_path, data, name="x.toml"):
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data))
    return path


def error(data, overrides=()):
    with pytest.raises(CaseError) as info:
        case_from_dict(data, source="cases/x.toml", overrides=overrides)
    assert "\n" not in str(info.value)
    return info.value


def test_defaults_resolved(tmp_path):
    case = load_case(write(tmp_path, MINIMAL, "rb2d.toml"))
    assert case.name == "rb2d" and case.output.directory == "runs/rb2d"
    assert case.cell.height == 1.0 and case.cell.depth_ratio is None
    assert case.resolution.smoothing_ratio == 2.2 and case.resolution.lattice == "auto"
    assert case.numerics.sound_speed is None and case.numerics.sound_speed_factor is None
    assert case.numerics.background_pressure_factor is None  # chosen by rbcsph.fluids.model
    assert case.output.interval == pytest.approx(50.0 / 20)
    assert case.fluid.gravity == 9.81 and case.fluid.pressure == 1e5
    assert case.fluid.reference_temperature is None
    assert case.render.size == (1280, 720) and case.render.fields == ("temperature", "velocity")
    assert case.initial.wavenumber == 3.117 and case.run.max_steps is None
    with pytest.raises(Exception):
        case.cell.height = 2.0  # frozen
    assert "\n" not in repr(case) and "rb2d" in repr(case)


def test_derived_defaults_3d_and_eos_tables():
    case = case_from_dict(case_dict(dim=3, cell__aspect_ratio=1.5))
    assert case.cell.depth_ratio == 1.5
    he = case_from_dict(case_dict(fluid={"eos": "helium"}))
    assert he.fluid.helium.temperature_margin == 0.5
    qf = case_from_dict(case_dict(fluid={"eos": "quadratic_fit", "viscosity": 1e-5, "conductivity": 0.02}))
    assert qf.fluid.quadratic_fit.preset == "thesis_helium"
    qf = case_from_dict(case_dict(fluid={"eos": "quadratic_fit", "viscosity": 1e-5, "conductivity": 0.02,
                                         "quadratic_fit": {"coefficients_file": "fit.toml"}}))
    assert qf.fluid.quadratic_fit.preset is None
    sg = {"gamma": 1.4, "sound_speed": 300.0, "heat_capacity_v": 700.0, "density": 1.2, "pressure": -1e3}
    case = case_from_dict(case_dict(fluid={"eos": "stiffened_gas", "rayleigh": 1e5, "prandtl": 0.7,
                                           "stiffened_gas": sg}))
    assert case.fluid.stiffened_gas.gamma == 1.4


@pytest.mark.parametrize("key", REQUIRED)
def test_missing_required_key_is_named(key):
    err = error(case_dict(**{key.replace(".", "__"): None}))
    assert err.key == key and f"{key}" in err.message and "missing" in err.message


@pytest.mark.parametrize("changes, unknown, suggestion", [
    ({"cell__aspect": 2.0}, "cell.aspect", "cell.aspect_ratio"),
    ({"dimm": 2}, "dimm", "dim"),
    ({"numerics__sound_sped": 3.0}, "numerics.sound_sped", "numerics.sound_speed"),
    ({"fluid__helium": {"temperature_margn": 1.0}, "fluid__eos": "helium"}, "fluid.helium.temperature_margn",
     "fluid.helium.temperature_margin"),
])
def test_unknown_key_names_nearest(changes, unknown, suggestion):
    err = error(case_dict(**changes))
    assert err.key == unknown
    assert str(err) == f"cases/x.toml: unknown key '{unknown}' (did you mean '{suggestion}'?)"


@pytest.mark.parametrize("changes, key, allowed", [
    ({"plates__t_cold": -3.0}, "plates.t_cold", "> 0 K (got -3.0)"),
    ({"plates__t_cold": 0.0}, "plates.t_cold", "> 0 K"),
    ({"cell__height": -1.0}, "cell.height", "> 0 m"),
    ({"resolution__particles_per_height": 3}, "resolution.particles_per_height", "[8, 2000] (got 3)"),
    ({"resolution__smoothing_ratio": 5.0}, "resolution.smoothing_ratio", "[1, 3]"),
    ({"cell__aspect_ratio": 100.0}, "cell.aspect_ratio", "(0, 64]"),
    ({"numerics__cfl": 0.0}, "numerics.cfl", "(0, 1]"),
    ({"render__size": [32, 720]}, "render.size[0]", "[64, 8192] pixels"),
    ({"cell__height": math.nan}, "cell.height", "finite"),
    ({"run__t_end": math.inf}, "run.t_end", "finite"),
    ({"fluid__gravity": -math.inf}, "fluid.gravity", "finite"),
    ({"fluid__stiffened_gas": {"gamma": 1.4, "sound_speed": 1.0, "heat_capacity_v": 1.0, "density": 1.0,
                               "pressure": math.nan}, "fluid__eos": "stiffened_gas"},
     "fluid.stiffened_gas.pressure", "finite"),
])
def test_out_of_range_names_key_and_range(changes, key, allowed):
    err = error(case_dict(**changes))
    assert err.key == key and str(err).startswith(f"cases/x.toml: {key}: must be")
    assert allowed in str(err)


def test_exact_message_for_cold_plate():
    assert str(error(case_dict(plates__t_cold=-3.0))) == "cases/x.toml: plates.t_cold: must be > 0 K (got -3.0)"


@pytest.mark.parametrize("changes, key, text", [
    ({"run__t_end": "long"}, "run.t_end", "must be a number (got 'long')"),
    ({"run__seed": 1.5}, "run.seed", "must be an integer"),
    ({"resolution__particles_per_height": 64.0}, "resolution.particles_per_height", "must be an integer"),
    ({"numerics__viscosity": 1}, "numerics.viscosity", "true or false"),
    ({"cell__sides": "wall"}, "cell.sides", "did you mean 'walls'"),
    ({"cell": 3}, "cell", "must be a table"),
    ({"dim": 4}, "dim", "[2, 3]"),
    ({"render__size": [640]}, "render.size", "2 item"),
])
def test_wrong_type(changes, key, text):
    err = error(case_dict(**changes))
    assert err.key == key and text in str(err)


def test_several_errors_joined():
    err = error(case_dict(plates__t_cold=-3.0, cell__height=-1.0))
    assert "; " in err.message and "plates.t_cold" in err.message and "cell.height" in err.message


def test_toml_syntax_error_has_line_and_column(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("dim = 2\n[cell]\naspect_ratio = = 2\n")
    with pytest.raises(CaseError) as info:
        load_case(path)
    assert str(info.value).startswith(f"{path}: invalid TOML") and "line 3, column" in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(CaseError) as info:
        load_case(tmp_path / "nope.toml")
    assert str(info.value) == f"{tmp_path / 'nope.toml'}: no such file"


def test_cross_field_rules():
    err = error(case_dict(numerics={"sound_speed": 30.0, "sound_speed_factor": 20.0}))
    assert err.message == "give numerics.sound_speed or numerics.sound_speed_factor, not both"
    assert "not both" in error(case_dict(numerics={"background_pressure": 1.0,
                                                   "background_pressure_factor": 0.1})).message
    err = error(case_dict(fluid__viscosity=1e-3))
    assert err.key.startswith("fluid.") and "not both" in err.message
    assert error(case_dict(fluid__rayleigh=None)).key == "fluid.rayleigh"
    assert error(case_dict(fluid__rayleigh=None, fluid__prandtl=None)).key == "fluid.viscosity"
    err = error(case_dict(fluid={"eos": "helium", "rayleigh": 1e4, "prandtl": 0.7}))
    assert "linear" in err.message
    err = error(case_dict(plates__t_hot=290.0))
    assert err.key == "plates.t_hot" and "plates.t_cold" in err.message
    case_from_dict(case_dict(plates__t_hot=299.0))  # quiescent test: equality allowed
    assert "0.5" in error(case_dict(fluid__expansion=0.5)).message
    sg = {"gamma": 1.4, "sound_speed": 1.0, "heat_capacity_v": 1.0, "density": 1.0, "pressure": 0.0}
    assert error(case_dict(fluid__stiffened_gas=sg)).key == "fluid.stiffened_gas"
    assert error(case_dict(fluid__eos="stiffened_gas")).key == "fluid.stiffened_gas"
    assert error(case_dict(cell__depth_ratio=1.0)).key == "cell.depth_ratio"


@pytest.mark.parametrize("dim, lattice", [(2, "bcc"), (2, "cubic"), (3, "hexagonal"), (3, "square")])
def test_lattice_dim_mismatch(dim, lattice):
    err = error(case_dict(dim=dim, resolution__lattice=lattice))
    assert err.key == "resolution.lattice" and f"{dim}-D" in err.message


def test_overrides(tmp_path):
    path = write(tmp_path, MINIMAL)
    case = load_case(path, ["run.t_end=2.5", 'cell.sides="walls"', "fluid.rayleigh=1e4", "run.seed=7",
                            "numerics.viscosity=false", "render.size=[640, 480]"])
    assert case.run.t_end == 2.5 and case.cell.sides == "walls" and case.run.seed == 7
    assert case.output.interval == pytest.approx(2.5 / 20) and case.numerics.viscosity is False
    assert case.render.size == (640, 480)
    assert load_case(path, ["cell.sides=walls"]).cell.sides == "walls"  # bare word
    sg = "{gamma = 1.4, sound_speed = 300.0, heat_capacity_v = 700.0, density = 1.2, pressure = 0.0}"
    case = load_case(path, ["fluid.eos=stiffened_gas", f"fluid.stiffened_gas={sg}",
                            "fluid.stiffened_gas.gamma=1.67"])
    assert case.fluid.stiffened_gas.gamma == 1.67


@pytest.mark.parametrize("override, key, text", [
    ("cell.aspect=3", "cell.aspect", "did you mean 'cell.aspect_ratio'"),
    ("run.t_end=soon", "run.t_end", "must be a number"),
    ("run.t_end.x=1", "run.t_end.x", "not a table"),
    ("plates", None, "section.key=value"),
])
def test_bad_override_is_named(tmp_path, override, key, text):
    with pytest.raises(CaseError) as info:
        load_case(write(tmp_path, MINIMAL), [override])
    assert info.value.key == key and text in str(info.value) and f"override {override!r}" in str(info.value)


def test_round_trip(tmp_path):
    for data in (MINIMAL, case_dict(dim=3, numerics={"sound_speed": 40.0}, run__max_steps=10,
                                    fluid={"eos": "helium"}, render__fields=["velocity"])):
        case = case_from_dict(data, source=str(tmp_path / "rt.toml"))
        (tmp_path / "other.toml").write_text(case.to_toml())
        assert load_case(tmp_path / "other.toml") == case
        written = write_resolved(case, tmp_path / "out")
        assert written.name == "case.resolved.toml"
        assert load_case(written) == case
        assert case_from_dict(case.to_dict()) == case
        assert isinstance(case, Case)


# --- property test: arbitrary damage gives a Case or a CaseError, nothing else ---

SCALARS = st.one_of(
    st.integers(min_value=-(10**30), max_value=10**30), st.integers(),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e308, -1e308, 5e-324, 10**400]),
    st.text(max_size=8), st.booleans(), st.sampled_from(["walls", "linear", "bcc", "helium", "mode"]),
)
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=6), inner, max_size=3)), max_leaves=6)


def _paths(node, prefix=()):
    for k, v in node.items():
        yield prefix + (k,)
        if isinstance(v, dict):
            yield from _paths(v, prefix + (k,))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_mutations_give_case_or_case_error(data):
    case = copy.deepcopy(MINIMAL)
    for _ in range(data.draw(st.integers(1, 4))):
        path = data.draw(st.sampled_from(list(_paths(case)) + [("new",), ("fluid", "new")]))
        node = case
        for p in path[:-1]:
            node = node.get(p) if isinstance(node.get(p), dict) else {}
        action = data.draw(st.sampled_from(["drop", "replace"]))
        if action == "drop":
            node.pop(path[-1], None)
        else:
            node[path[-1]] = data.draw(VALUES)
    try:
        result = case_from_dict(case, source="cases/h.toml")
    except CaseError as err:
        assert str(err).startswith("cases/h.toml: ") and "\n" not in str(err)
    else:
        assert isinstance(result, Case)
        assert case_from_dict(result.to_dict()) == result
