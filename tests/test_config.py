"""Config loading: round trips, unit keys, and one clear error for each kind of bad value."""

import copy
import math

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hexjax.config import ConfigError, convert, load_config, parse_config, with_overlay

from .helpers import DEFAULT_CONFIG


@pytest.fixture(scope="module")
def raw():
    return yaml.safe_load(DEFAULT_CONFIG.read_text())


def with_value(raw, section, key, value):
    data = copy.deepcopy(raw)
    data[section][key] = value
    return data


def test_default_config_is_si_inside(raw):
    config = load_config(DEFAULT_CONFIG)
    assert config.inertia.platform_mass == pytest.approx(2.2639), "thesis plate mass"
    mm = raw["geometry"]["crank_length_mm"]
    assert config.geometry.crank_length == pytest.approx(mm / 1000), "mm → m"
    deg = raw["servo"]["angle_limit_deg"]
    assert config.servo.angle_limit == pytest.approx(math.radians(deg)), "deg → rad"


@pytest.mark.parametrize("seed", range(4))
def test_dump_reads_back_bit_for_bit(tmp_path, seed):
    # Other values than the default's: unit conversion (mm -> m, deg -> rad) on load must not
    # move one by an ulp (a sweep's config, re-read, would then plan another problem).
    rng = np.random.default_rng(seed)
    config = load_config(DEFAULT_CONFIG)
    shown = config.to_yaml_dict()
    overlay = {
        section: {
            key: value * (1 + 1e-3 * rng.standard_normal())
            for key, value in shown[section].items()
            if isinstance(value, float) and key.endswith(("_mm", "_deg"))
        }
        for section in ("geometry", "servo", "joints", "workspace")
    }
    config = with_overlay(config, overlay)
    config.dump(tmp_path / "config.yaml")
    again = load_config(tmp_path / "config.yaml")
    flat_again, flat = dict(_flatten(again.model_dump())), dict(_flatten(config.model_dump()))
    assert flat_again.keys() == flat.keys(), "same fields"
    for key, value in flat.items():
        assert flat_again[key] == value, key


def _flatten(value, prefix=""):
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _flatten(v, f"{prefix}.{k}")
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            yield from _flatten(v, f"{prefix}[{i}]")
    else:
        yield prefix, value


def test_si_and_display_units_agree(raw):
    data = copy.deepcopy(raw)
    mm = data["geometry"].pop("rod_length_mm")
    data["geometry"]["rod_length_m"] = mm / 1000
    assert parse_config(data) == parse_config(raw), "rod_length_m and rod_length_mm"


def test_geometry_is_a_pytree_with_array_leaves():
    import jax

    geom = convert.geometry(load_config(DEFAULT_CONFIG))
    leaves = jax.tree_util.tree_leaves(geom)
    assert len(leaves) == 8, "eight array leaves; branch is static"
    assert all(hasattr(leaf, "shape") for leaf in leaves), "leaves are arrays"


@pytest.mark.parametrize(
    "section, key, value, expected",
    [
        ("geometry", "crank_length_mm", -5.0, r"geometry\.crank_length_mm = -5\.0: must be > 0 mm"),
        ("geometry", "branch", 3, r"branch = 3: must be \+1 or -1"),
        ("geometry", "crank_length_mmm", 5.0, r"crank_length_mmm: unknown key; allowed here"),
        ("geometry", "crank_length", 5.0, r"needs a unit in its key: one of crank_length_mm"),
        ("geometry", "crank_length_m", 0.05, r"'crank_length' given twice"),
        (
            "joints",
            "platform_cone_limit_deg",
            95.0,
            r"joints\.platform_cone_limit_deg = 95\.0: must be > 0 deg and < 90",
        ),
        ("servo", "torque_limit_N_m", "lots", r"servo\.torque_limit_N_m = 'lots'"),
        ("workspace", "z_mm", [10, 140], r"z_mm = \[10, 140\]: must contain home"),
        ("singularity", "type2_threshold", 1.5, r"type2_threshold = 1\.5: must be >= 0 and < 1"),
        ("inertia", "platform_inertia_kg_m2", [0.01, -1, 0.02], r"platform_inertia_kg_m2\.1 = -1"),
        (
            "simulation",
            "multisine_band_Hz",
            [0.5, 0.1],
            r"simulation: multisine_band_Hz = \[0\.5, 0\.1\]: must be 0 < lo < hi$",
        ),
    ],
)
def test_bad_values_name_field_value_and_range(raw, section, key, value, expected):
    with pytest.raises(ConfigError, match=expected):
        parse_config(with_value(raw, section, key, value))


def test_a_multisine_band_above_half_the_control_rate_is_refused_for_a_multisine_only(raw):
    band = with_value(raw, "simulation", "multisine_band_Hz", [1, 600])  # 1 kHz control rate
    assert parse_config(band).simulation.multisine_band == (1, 600), "the thesis path ignores it"
    multisine = with_value(band, "simulation", "reference", "multisine")
    with pytest.raises(ConfigError, match=r"\[1, 600\] with reference multisine: .* < 500, half"):
        parse_config(multisine)


def geometry_of(data):
    """The checked geometry of a config given as a dict (where the home pose is checked)."""
    return convert.geometry(parse_config(data))


def test_rods_that_cannot_reach_home_name_the_legs(raw):
    with pytest.raises(ConfigError, match=r"the rods cannot reach the home pose \(leg 1 margin"):
        geometry_of(with_value(raw, "geometry", "rod_length_mm", 1.0))


def test_level_home_needs_a_long_enough_rod(raw):
    data = copy.deepcopy(raw)
    data["geometry"]["home_height_mm"] = None
    geometry_of(data)
    data["geometry"]["rod_length_mm"] = 1.0
    with pytest.raises(ConfigError, match=r"rod_length is too short .* with the cranks horizontal"):
        geometry_of(data)


def test_servo_limit_below_home_angles(raw):
    data = with_value(raw, "geometry", "home_height_mm", raw_home_height_mm(raw) + 20)
    geometry_of(data)
    data["servo"]["angle_limit_deg"] = 0.5
    with pytest.raises(ConfigError, match=r"servo\.angle_limit_deg = 0\.500: the home pose needs"):
        geometry_of(data)


def raw_home_height_mm(raw):
    return 1e3 * float(geometry_of(raw).home_height)


def test_missing_field_says_how_to_give_it(raw):
    data = copy.deepcopy(raw)
    del data["servo"]["torque_limit_N_m"]
    with pytest.raises(ConfigError, match=r"servo\.torque_limit_N_m: missing; give it with a unit"):
        parse_config(data)


def test_unreadable_file_is_a_config_error(tmp_path):
    (tmp_path / "bad.yaml").write_text("geometry: [unclosed")
    with pytest.raises(ConfigError, match="cannot read config") as raised:
        load_config(tmp_path / "bad.yaml")
    assert "<unicode string>" not in str(raised.value), "the YAML error names the file"
    assert f'in "{tmp_path / "bad.yaml"}", line 1' in str(raised.value)
    with pytest.raises(ConfigError, match="cannot read config"):
        load_config(tmp_path / "absent.yaml")


def _leaf_paths(data, prefix=()):
    for key, value in data.items():
        if isinstance(value, dict):
            yield from _leaf_paths(value, prefix + (key,))
        else:
            yield prefix + (key,)


_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
    st.lists(st.floats(-1e3, 1e3), max_size=4),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)


@settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_fuzzed_configs_give_only_clear_errors(raw, data):
    mutated = copy.deepcopy(raw)
    paths = list(_leaf_paths(raw))
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(paths))
        node = mutated
        for part in path[:-1]:
            node = node[part]
        if data.draw(st.booleans()):
            node[path[-1]] = data.draw(_VALUES)
        else:
            node[data.draw(st.sampled_from([path[-1] + "x", "extra", path[-1].split("_")[0]]))] = (
                1.0
            )
    try:
        geom = geometry_of(mutated)
    except ConfigError as err:
        message = str(err)
        assert message.startswith("invalid config"), message
        assert "\n  " in message, "each problem on its own line"
    else:
        assert np.isfinite(float(geom.home_height)), "accepted config has a home pose"
