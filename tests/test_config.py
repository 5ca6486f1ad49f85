"""Configuration overrides: dotted keys, TOML files, and clear errors."""

import pytest

from reactive_stepping.config import apply_overrides, flatten, load_toml, parse_set_options
from reactive_stepping.control.config import ControllerConfig
from reactive_stepping.errors import InvalidInputError, UnknownNameError


def test_dotted_override_replaces_one_value():
    cfg = apply_overrides(
        ControllerConfig(),
        {"stepping.alpha_stance_widths": "0.05", "indicators.lift.linear_omega": 3},
    )
    assert cfg.stepping.alpha_stance_widths == 0.05
    assert cfg.indicators.lift.linear_omega == 3.0
    assert ControllerConfig().stepping.alpha_stance_widths == 0.222  # the default is untouched


def test_tuple_and_bool_overrides():
    cfg = apply_overrides(
        ControllerConfig(),
        {"postural.com_stiffness_omega2": "30,30,50", "stepping.collision_avoidance": "false"},
    )
    assert cfg.postural.com_stiffness_omega2 == (30.0, 30.0, 50.0)
    assert cfg.stepping.collision_avoidance is False


def test_unknown_key_names_the_allowed_keys():
    with pytest.raises(UnknownNameError, match=r"stepping\.alpha_stance_widths"):
        apply_overrides(ControllerConfig(), {"stepping.alpha": 1.0})


@pytest.mark.parametrize("value", ["abc", "nan", "inf"])
def test_bad_number_is_rejected(value):
    with pytest.raises(InvalidInputError, match=r"stepping\.alpha_stance_widths"):
        apply_overrides(ControllerConfig(), {"stepping.alpha_stance_widths": value})


def test_set_option_parsing():
    assert parse_set_options(["a.b=1", " c = x "]) == {"a.b": "1", "c": "x"}
    with pytest.raises(InvalidInputError, match="KEY=VALUE"):
        parse_set_options(["novalue"])


def test_toml_file(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(
        "[stepping]\nalpha_stance_widths = 0.3\n[indicators.target]\nangular_omega = 7\n"
    )
    cfg = apply_overrides(ControllerConfig(), flatten(load_toml(path)))
    assert cfg.stepping.alpha_stance_widths == 0.3 and cfg.indicators.target.angular_omega == 7.0
    with pytest.raises(InvalidInputError, match="does not exist"):
        load_toml(tmp_path / "missing.toml")
    (tmp_path / "bad.toml").write_text("[[[")
    with pytest.raises(InvalidInputError, match="not valid TOML"):
        load_toml(tmp_path / "bad.toml")
