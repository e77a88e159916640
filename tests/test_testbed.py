"""Single-wheel testbed: dynamic MJX path against the steady-state path, CLI and data format."""
from __future__ import annotations

import numpy as np
import pytest

from rcast_jax.cli.main import main as rcast
from rcast_jax.scenarios import testbed as tb
from rcast_jax.scenarios import treads
from rcast_jax.terramechanics import ModelSpec, load_soil
from rcast_jax.terramechanics.forces import slip_ratio
from rcast_jax.wheeldata import REQUIRED_COLUMNS, read_csv

RANK_PROMOTION = "allow"  # MJX internals broadcast implicitly
AGREEMENT = 0.02  # issue: dynamic steady state within 2 % of the steady-state path (slips 0.1 to 0.7)


@pytest.mark.parametrize("slip", [-1.0, -0.6, -0.2, 0.0, 0.3, 0.9])
def test_spin_rate_gives_the_commanded_slip(slip):
    r, v = 0.1, 0.05
    w = float(tb.spin_rate(v, r, slip))
    assert float(slip_ratio(v, r * w)) == pytest.approx(slip, abs=1e-12)


def test_dynamic_testbed_matches_steady_state():
    soil = load_soil("dry_sand")
    ids, wheels = zip(*treads.five_treads())
    slips = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
    spec = ModelSpec(effects=("grouser_thrust",))
    st = tb.TestbedSettings(trials=2)
    sel = [0, 2, 4]
    args = ([soil], ["dry_sand"], [wheels[i] for i in sel], [ids[i] for i in sel], [30.0], slips)
    a = tb.run(*args, mode="steady", spec=spec, settings=st)
    b = tb.run(*args, mode="dynamic", spec=spec, settings=st)
    np.testing.assert_array_equal(a.slip, b.slip)
    assert np.all(np.abs(b.drawbar_pull_N - a.drawbar_pull_N) <= AGREEMENT * np.abs(a.drawbar_pull_N))
    assert np.all(np.abs(b.sinkage_m - a.sinkage_m) <= AGREEMENT * a.sinkage_m)
    np.testing.assert_allclose(b.extra["vertical_force_N"], 30.0, rtol=1e-6)  # the dead weight is carried
    # trials differ (soil preparation) but are reproducible with the seed
    assert np.std(a.drawbar_pull_N[::2] - a.drawbar_pull_N[1::2]) > 0
    a2 = tb.run(*args, mode="steady", spec=spec, settings=st)
    np.testing.assert_array_equal(a.drawbar_pull_N, a2.drawbar_pull_N)


def test_testbed_cli_writes_standard_format_and_plot(tmp_path):
    out = tmp_path / "tb"
    code = rcast(["testbed", "--soil", "lete_sand", "--set", "cohesion=900", "--radius", "0.1", "--width", "0.06",
                  "--grousers", "12", "--grouser-height", "0.005", "--load", "40", "--slips=-0.5,0.1,0.4",
                  "--effects", "grouser_thrust,slip_sinkage", "--trials", "2", "--out", str(out)])
    assert code == 0
    ds = read_csv(out / "testbed.csv")
    assert ds.columns[:len(REQUIRED_COLUMNS)] == list(REQUIRED_COLUMNS)
    assert len(ds) == 6 and set(np.round(ds.slip, 6)) == {-0.5, 0.1, 0.4}
    assert np.all(ds.vertical_load_N == 40.0) and np.all(ds.grouser_count == 12)
    assert "rcast-jax" in ds.meta.get("package", "")
    assert (out / "testbed.png").stat().st_size > 20_000


@pytest.mark.parametrize("argv,needle", [
    (["--slips", "0.1,1.0"], "--slips: 1 is out of range; allowed: [-1, 1)"),
    (["--slips", "0.1", "--radius", "-1"], "--radius = '-1' is out of range"),
])
def test_testbed_cli_rejects_bad_arguments(tmp_path, capsys, argv, needle):
    base = {"--soil": "dry_sand", "--radius": "0.1", "--width": "0.05", "--load": "20", "--out": str(tmp_path)}
    for i in range(0, len(argv), 2):
        base[argv[i]] = argv[i + 1]
    flat = ["testbed"] + [x for kv in base.items() for x in kv]
    with pytest.raises(SystemExit):
        rcast(flat)
    assert needle in capsys.readouterr().err


def test_testbed_cli_rejects_bad_soil_override(tmp_path, capsys):
    code = rcast(["testbed", "--soil", "dry_sand", "--set", "friction_angle_deg=95", "--radius", "0.1", "--width",
                  "0.05", "--load", "20", "--slips", "0.2", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err
    assert "friction_angle_deg" in err and "< 90" in err
    code = rcast(["testbed", "--soil", "dry_sand", "--effects", "magic", "--radius", "0.1", "--width", "0.05",
                  "--load", "20", "--slips", "0.2", "--out", str(tmp_path)])
    assert code == 2 and "magic" in capsys.readouterr().err
