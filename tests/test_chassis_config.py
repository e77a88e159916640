"""Chassis TOML loading and validation: clear errors naming file, key and allowed range."""
from __future__ import annotations

import re

import numpy as np
import pytest

from rcast_jax.chassis import load_chassis
from rcast_jax.core.errors import ConfigError

RB_VAL_TEXT = (Path := __import__("pathlib").Path)(__file__).resolve().parents[1].joinpath(
    "configs", "chassis", "rb_val.toml").read_text()


def test_rb_val_is_the_canonical_rover(rb_val):
    """Every number of the issue's canonical rover, exactly."""
    c = rb_val
    assert c.track == 0.80 and c.gravity == 9.81
    assert (c.wheel_radius, c.wheel_width, c.wheel_mass) == (0.125, 0.10, 1.5)
    assert c.rear_wheel == (-0.50, -0.30) and c.bogie_pivot == (0.20, -0.15)
    assert c.rocker_mass == 3.0 and c.rocker_com == (-0.15, -0.12)
    assert c.middle_wheel == (-0.20, -0.15) and c.front_wheel == (0.25, -0.15)
    assert c.bogie_mass == 2.0 and c.bogie_com == (0.025, -0.08)
    assert c.body_mass == 40.0 and c.body_com == (0.05, 0.0, 0.10)
    assert c.total_mass == pytest.approx(40 + 2 * (3 + 2) + 6 * 1.5)


def _write(tmp_path, text, name="bad.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("old,new,key,allowed", [
    ("radius = 0.125", "radius = -0.1", "wheels.radius", "> 0"),
    ("mass = 40.0", "mass = 0.0", "body.mass", "> 0"),
    ("mass = 3.0 ", "mass = -3.0 ", "rocker.mass", "> 0"),
    ("width = 0.10", "width = 0.0", "wheels.width", "> 0"),
    ("front_wheel = [0.25, -0.15]", "front_wheel = [-0.05, -0.15]", "bogie.front_wheel", "2 * wheels.radius"),
    ("middle_wheel = [-0.20, -0.15]\nfront_wheel = [0.25, -0.15]",
     "middle_wheel = [-0.20, -1.0]\nfront_wheel = [0.25, -1.0]", "rocker.rear_wheel", "ground line"),
    ("middle_wheel = [-0.20, -0.15]\nfront_wheel = [0.25, -0.15]",
     "middle_wheel = [-0.20, 0.15]\nfront_wheel = [0.25, 0.15]", "rocker.bogie_pivot", "clearance > 0"),
    ("track = 0.80", "track = 0.05", "track", "wheels.width"),
])
def test_bad_values_name_file_key_and_range(tmp_path, old, new, key, allowed):
    assert old in RB_VAL_TEXT
    p = _write(tmp_path, RB_VAL_TEXT.replace(old, new, 1))
    with pytest.raises(ConfigError) as ei:
        load_chassis(p)
    msg = str(ei.value)
    assert str(p) in msg and key in msg and allowed in msg, msg


def test_missing_and_unknown_keys(tmp_path):
    p = _write(tmp_path, RB_VAL_TEXT.replace("mass = 1.5", ""))
    with pytest.raises(ConfigError, match=re.escape("key 'wheels.mass' is missing")):
        load_chassis(p)
    p = _write(tmp_path, RB_VAL_TEXT.replace("mass = 1.5", "mass = 1.5\nradiuss = 0.2"), "typo.toml")
    with pytest.raises(ConfigError, match=r"typo\.toml: key 'wheels\.radiuss' is not a known key"):
        load_chassis(p)
    p = _write(tmp_path, "family = 'rocker_bogie'\n[body\n", "syntax.toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_chassis(p)
    with pytest.raises(ConfigError, match="neither a chassis file nor a known chassis name"):
        load_chassis("no_such_rover")


def test_modified_chassis_loads(tmp_path):
    p = _write(tmp_path, RB_VAL_TEXT.replace("radius = 0.125", "radius = 0.10").replace("mass = 40.0", "mass = 30.0"),
               "mod.toml")
    c = load_chassis(p)
    assert c.wheel_radius == 0.10 and c.body_mass == 30.0 and c.name == "rb_val"
    assert np.isfinite(c.total_mass)
