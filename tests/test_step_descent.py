"""Dynamic step descent (MJX, PID on mu) against the quasi-static analysis (issue: within 0.01 in mu)."""
from __future__ import annotations

import csv

import numpy as np
import pytest

from rcast_jax.cli.main import main as rcast
from rcast_jax.scenarios import step_descent

RANK_PROMOTION = "allow"  # MJX internals broadcast implicitly
MU_TOL = 0.01  # the acceptance threshold


def _read(path):
    with open(path) as fh:
        rows = [r for r in csv.DictReader(line for line in fh if not line.startswith("#"))]
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.mark.slow
def test_rb_val_dynamic_matches_quasistatic(rb_val):
    res = step_descent.run(rb_val, step_descent.StepDescentSettings())
    inside = (res.z > 0) & (res.z < 0.30)
    assert inside.sum() >= 25
    assert np.all(np.isfinite(res.mu_dynamic))
    assert np.max(np.abs(res.mu_dynamic - res.mu_quasistatic)[inside]) < MU_TOL
    assert np.max(np.abs(res.z_measured - res.z)) < 1e-3  # the controller reached every set point
    assert np.max(res.max_depth) < 2e-4  # penalty penetration far below the geometry's scale


@pytest.mark.slow
@pytest.mark.parametrize("height,edits", [  # a different step height and a modified chassis file, in one run
    (0.20, {"radius = 0.125": "radius = 0.10", "mass = 40.0": "mass = 30.0",
            "bogie_pivot = [0.20, -0.15]": "bogie_pivot = [0.22, -0.16]"}),
])
def test_cli_other_step_height_and_modified_chassis(tmp_path, height, edits):
    from tests.test_chassis_config import RB_VAL_TEXT

    text = RB_VAL_TEXT
    for a, b in edits.items():
        assert a in text
        text = text.replace(a, b, 1)
    chassis = tmp_path / "mod.toml"
    chassis.write_text(text)
    out = tmp_path / "out"
    code = rcast(["validate", "step-descent", "--chassis", str(chassis), "--step-height", str(height),
                  "--out", str(out)])
    assert code == 0
    data = _read(out / "step_descent.csv")
    assert list(data)[:3] == ["z_m", "mu_quasistatic", "mu_dynamic"]
    z = data["z_m"]
    assert np.sum((z > 0) & (z < height)) >= 25 and np.all(np.diff(z) < 0)
    assert np.max(np.abs(data["mu_dynamic"] - data["mu_quasistatic"])) < MU_TOL
    assert (out / "step_descent.png").stat().st_size > 10_000


def test_cli_rejects_unreachable_step(tmp_path, capsys):
    code = rcast(["validate", "step-descent", "--step-height", "2.5", "--out", str(tmp_path / "x")])
    assert code == 2
    err = capsys.readouterr().err
    assert "--step-height" in err and "2.5" in err and "allowed" in err
    with pytest.raises(SystemExit) as ei:
        rcast(["validate", "step-descent", "--step-height", "-1", "--out", str(tmp_path / "x")])
    assert ei.value.code == 2
    err = capsys.readouterr().err
    assert "--step-height = '-1' is out of range; allowed: > 0 [m]" in err
