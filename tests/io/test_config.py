"""Parameters and configuration files: defaults, validation, unknown keys."""

import math
from pathlib import Path

import pytest

from stzgran.parameters import PAPER_PARAMETERS, STZParameters, resolve_parameters
from stzgran.status import InputError

ROOT = Path(__file__).resolve().parents[2]


def test_bundled_config_equals_builtin_defaults():
    assert resolve_parameters(ROOT / "configs" / "lemaitre2002.toml") == STZParameters()
    assert PAPER_PARAMETERS.to_dict() == dict(gamma=10.23, mu=0.98, ell=0.99, E0=1.0,
                                              alpha=1.0, eps0=1.0)


@pytest.mark.parametrize("value", [0.0, -1.0, math.inf, math.nan, "abc", None])
def test_parameters_must_be_finite_and_positive(value):
    with pytest.raises(InputError, match="gamma"):
        STZParameters(gamma=value)


def test_unknown_parameter_is_named():
    with pytest.raises(InputError, match="unknown parameter 'gama'"):
        STZParameters().with_(gama=1.0)


def test_overrides_replace_config_values(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[parameters]\ngamma = 5.0\nmu = 2.0\n")
    params = resolve_parameters(cfg, {"mu": 3.0, "ell": None})
    assert (params.gamma, params.mu, params.ell) == (5.0, 3.0, 0.99)


@pytest.mark.parametrize("text, message", [
    ("[parameters]\ngama = 1.0\n", "unknown parameter 'gama'"),
    ("[solver]\nN = 3\n", "unknown key 'solver'"),
    ("[parameters]\nmu = -1.0\n", "mu must be finite and positive"),
    ("[parameters]\nmu = 'big'\n", "mu must be a number"),
    ("[parameters]\nmu = true\n", "mu must be a number"),
    ("[parameters\nmu = 1\n", "not valid TOML"),
    ("parameters = 3\n", "must be a table"),
])
def test_bad_config_files(tmp_path, text, message):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    with pytest.raises(InputError, match=message):
        resolve_parameters(cfg)


def test_missing_config_file(tmp_path):
    with pytest.raises(InputError, match="not found"):
        resolve_parameters(tmp_path / "nope.toml")
