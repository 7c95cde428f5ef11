"""An input error is one line even when a user's value carries control characters."""

import tomllib

import pytest

from fsnn_toolbox.errors import ConfigError, FSNNInputError


def test_control_characters_are_escaped():
    assert str(ConfigError("a.toml: key: \n\x1b: bad")) == "a.toml: key: \\n\\x1b: bad"
    assert str(ConfigError("plain message")) == "plain message"


def test_scenario_model_file_name_with_newline():
    # found by the fuzz test: plant.model = "\n" printed a two-line error
    from fsnn_toolbox.sim import builtin_scenarios, scenario_from_dict

    base = tomllib.loads(builtin_scenarios()["paper_n2"].read_text())
    base["plant"]["model"] = "\n"
    with pytest.raises(FSNNInputError) as info:
        scenario_from_dict(base, source="fuzz.toml")
    assert "\n" not in str(info.value) and str(info.value).startswith("fuzz.toml: plant.model")
