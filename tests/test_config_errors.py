"""Config errors: every number finite, every range enforced, each error one line that names the
YAML key, the value as written and what is allowed."""

import copy
import math
import re
import typing

import pydantic
import pytest
import yaml
from pydantic import model_validator

from hexjax.config import TunedName, load_config, parse_config
from hexjax.config.fields import Section, error_message
from hexjax.errors import ConfigError

from .helpers import DEFAULT_CONFIG


@pytest.fixture(scope="module")
def raw():
    return yaml.safe_load(DEFAULT_CONFIG.read_text())


def _numbers(data, path=()):
    """The path of every number in a YAML mapping; a list element's path ends with its index."""
    items = data.items() if isinstance(data, dict) else enumerate(data)
    for key, value in items:
        if isinstance(value, (dict, list)):
            yield from _numbers(value, path + (key,))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            yield path + (key,)


def _with(raw, path, value):
    data = copy.deepcopy(raw)
    node = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    return data


def _message(data) -> str:
    with pytest.raises(ConfigError) as info:
        parse_config(data)
    return str(info.value)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_every_number_must_be_finite(raw, value):
    # Every field, defaults included, with its key in display units (as messages name it).
    full = parse_config(raw).to_yaml_dict()
    paths = list(_numbers(full))
    assert ("workspace", "z_mm", 1) in paths and ("control", "kp_rate") in paths, "lists too"
    for path in paths:
        key = ".".join(map(str, path))
        expected = f"invalid config:\n  {key} = {value!r}: must be a finite number"
        assert _message(_with(full, path, value)) == expected, key


def test_non_finite_yaml_and_strings_are_rejected(raw, tmp_path):
    data = _with(raw, ("control", "kp_rate"), "nan")
    assert "control.kp_rate = 'nan': must be a finite number" in _message(data)
    text = DEFAULT_CONFIG.read_text().replace("kd_rate: 0.01", "kd_rate: .inf")
    (tmp_path / "inf.yaml").write_text(text)
    with pytest.raises(ConfigError, match=r"control\.kd_rate = inf: must be a finite number"):
        load_config(tmp_path / "inf.yaml")


def test_an_integer_past_float_range_is_not_finite(raw):
    data = _with(raw, ("geometry", "rod_length_mm"), -(10**400))
    assert "geometry.rod_length_mm = -inf: must be a finite number" in _message(data)


@pytest.mark.parametrize(
    "key, bad, allowed",
    [
        ("kp_rate", -0.1, ">= 0"),
        ("kd_rate", -0.1, ">= 0"),
        ("kp_initial_N_m_rad", -1.0, ">= 0 N_m_rad"),
        ("kd_initial_N_m_s_rad", -1.0, ">= 0 N_m_s_rad"),
        ("switching_gain_N_m", 0.0, "> 0 N_m"),
        ("surface_slope_rad_s", 0.0, "> 0 rad_s"),
        ("boundary_layer_rad_s", -0.5, "> 0 rad_s"),
        ("natural_frequency_rad_s", 0.0, "> 0 rad_s"),
        ("damping_ratio", 0.0, "> 0"),
    ],
)
def test_controller_bounds_hold_for_one_value_and_each_of_six(raw, key, bad, allowed):
    one = _message(_with(raw, ("control", key), bad))
    assert one == f"invalid config:\n  control.{key} = {bad!r}: must be {allowed}"
    six = _message(_with(raw, ("control", key), [1.0, 1.0, 1.0, bad, 1.0, 1.0]))
    assert six == f"invalid config:\n  control.{key}.3 = {bad!r}: must be {allowed}"
    values = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    name = re.sub(r"_(N_m.*|rad_s)$", "", key)
    accepted = parse_config(_with(raw, ("control", key), list(values))).control
    assert getattr(accepted, name) == values, "a list of six positive values is accepted"


@pytest.mark.parametrize("values", [[1.0, 2.0, 3.0], [1.0] * 7, []])
def test_a_joint_value_is_one_number_or_six(raw, values):
    message = _message(_with(raw, ("control", "kp_rate"), values))
    expected = f"control.kp_rate = {values!r}: must be one number or a list of 6"
    assert message == "invalid config:\n  " + expected


def test_bounds_of_list_elements_are_stated_in_the_keys_unit(raw):
    data = _with(raw, ("inertia", "platform_inertia_kg_m2"), [0.01, -1.0, 0.02])
    assert "inertia.platform_inertia_kg_m2.1 = -1.0: must be > 0 kg_m2" in _message(data)
    data = _with(raw, ("joints", "crank_cone_limit_deg"), 90.0)
    assert "joints.crank_cone_limit_deg = 90.0: must be > 0 deg and < 90 deg" in _message(data)


def test_a_sections_own_check_prints_its_message_not_the_section(raw):
    data = _with(raw, ("workspace", "z_mm"), [10, 140])
    expected = "invalid config:\n  workspace: z_mm = [10, 140]: must contain home, lo < 0 < hi"
    assert _message(data) == expected


class _Checked(Section):
    """A root whose own check fails, as a whole-config check does (its input: the whole dict)."""

    length: float = 1.0

    @model_validator(mode="after")
    def _check(self) -> "_Checked":
        raise ValueError("geometry: the rods cannot reach the home pose")


def test_a_whole_config_check_prints_its_message_not_the_config():
    with pytest.raises(pydantic.ValidationError) as info:
        _Checked.model_validate({"length": 2.0})
    expected = "invalid config:\n  geometry: the rods cannot reach the home pose"
    assert error_message(info.value, _Checked) == expected


def test_a_held_tuning_parameter_must_be_one_of_the_tuned(raw):
    message = _message(raw | {"tune": {"fixed": ["switching_gain", "gain"]}})
    assert "tune.fixed" in message and "'gain'" in message, message
    assert "switching_gain" in message and "kd_initial" in message, "the allowed names"
    every = list(typing.get_args(TunedName))
    message = _message(raw | {"tune": {"fixed": every}})
    assert "tune" in message and "none to tune" in message, message
