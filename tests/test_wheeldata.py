"""Standard single-wheel data format (round trip, errors) and the loaders for the real measurements."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rcast_jax.core.errors import DataError
from rcast_jax.wheeldata import (
    REQUIRED_COLUMNS,
    WheelDataset,
    concat,
    convert,
    default_paths,
    load_cmu,
    load_roverdevkit,
    read_csv,
    t_quantile_975,
    write_csv,
)

HEADER = ",".join(REQUIRED_COLUMNS)
GOOD_ROW = "w1,0.1,0.05,12,0.005,20.0,0.2,1,3.5,0.7,0.012"


def make_ds(n: int = 7, seed: int = 0) -> WheelDataset:
    rng = np.random.default_rng(seed)
    return WheelDataset(
        wheel_id=np.array(["a", "b,with comma", 'q"uote'] * n)[:n],
        radius_m=rng.uniform(0.05, 0.3, n),
        width_m=rng.uniform(0.03, 0.2, n),
        grouser_count=np.array([0.0, 12.0, np.nan] * n)[:n],
        grouser_height_m=np.array([0.0, 1 / 3 * 0.01, np.nan] * n)[:n],
        vertical_load_N=rng.uniform(1.0, 100.0, n),
        slip=np.concatenate([[-1.0, np.nextafter(1.0, 0.0)], rng.uniform(-1, 1, n - 2)]),
        trial=np.arange(n),
        drawbar_pull_N=rng.normal(size=n) * 1e3,
        torque_Nm=np.where(np.arange(n) % 2 == 0, np.nan, rng.normal(size=n) * 1e-7),
        sinkage_m=rng.uniform(0, 0.05, n),
        extra={"slip_angle_rad": rng.uniform(0, 1.5, n), "lateral_force_N": np.full(n, np.nan),
               "source": np.array(["ding2011", "", "x y, z"] * n)[:n], "note": np.array(["12", "n/a", ""] * n)[:n]},
        source="test",
    )


def assert_same(a: WheelDataset, b: WheelDataset) -> None:
    assert a.columns == b.columns
    for c in a.columns:
        x, y = a[c], b[c]
        assert x.dtype.kind == y.dtype.kind, c
        if x.dtype.kind == "f":
            # exact, NaN in the same places
            assert np.array_equal(x, y, equal_nan=True), c
            assert np.array_equal(np.signbit(x), np.signbit(y)), c
        else:
            assert np.array_equal(x, y), c


def write_text(tmp_path, body: str, name: str = "d.csv"):
    p = tmp_path / name
    p.write_text(body)
    return p


# ---------------------------------------------------------------------- format
def test_round_trip_is_exact_and_keeps_extras(tmp_path):
    ds = make_ds()
    p = write_csv(tmp_path / "x.csv", ds, meta={"loader": "test", "filters": {"beta": 0}})
    back = read_csv(p)
    assert_same(ds, back)
    assert back.wheel_id.dtype.kind == "U" and back.trial.dtype == np.int64 and back.slip.dtype == np.float64
    assert back.extra["source"].dtype.kind == "U" and back.extra["slip_angle_rad"].dtype == np.float64
    assert back.meta["loader"] == "test" and back.meta["filters"] == '{"beta": 0}'
    text = p.read_text()
    assert text.startswith("# format:")
    header = next(line for line in text.splitlines() if not line.startswith("#"))
    assert header.split(",")[: len(REQUIRED_COLUMNS)] == list(REQUIRED_COLUMNS)
    # missing values are empty fields; a second trip is byte-identical
    assert ",nan" not in text.lower()
    p2 = write_csv(tmp_path / "y.csv", back, meta={"loader": "test", "filters": {"beta": 0}})
    strip = lambda t: [ln for ln in t.splitlines() if not ln.startswith("# source")]  # noqa: E731
    assert strip(p2.read_text()) == strip(text)


def test_missing_measurements_read_as_nan_and_columns_required(tmp_path):
    p = write_text(tmp_path, "# a comment\n" + HEADER + "\n" + "w1,0.1,0.05,,,20.0,0.2,3,1.5,,\n")
    ds = read_csv(p)
    assert len(ds) == 1 and ds.trial[0] == 3 and ds.drawbar_pull_N[0] == 1.5
    assert math.isnan(ds.torque_Nm[0]) and math.isnan(ds.sinkage_m[0]) and math.isnan(ds.grouser_count[0])
    assert ds.meta == {"a comment": ""}


def test_missing_column_is_named(tmp_path):
    cols = [c for c in REQUIRED_COLUMNS if c != "torque_Nm"]
    row = GOOD_ROW.split(",")
    del row[REQUIRED_COLUMNS.index("torque_Nm")]
    p = write_text(tmp_path, ",".join(cols) + "\n" + ",".join(row) + "\n")
    with pytest.raises(DataError, match="torque_Nm") as e:
        read_csv(p)
    assert str(p) in str(e.value) and e.value.column == "torque_Nm"


def test_non_numeric_value_names_file_row_and_column(tmp_path):
    bad = GOOD_ROW.replace(",3.5,", ",abc,")
    p = write_text(tmp_path, "# meta: 1\n" + HEADER + "\n" + GOOD_ROW + "\n" + GOOD_ROW + "\n" + bad + "\n")
    with pytest.raises(DataError) as e:
        read_csv(p)
    msg = str(e.value)
    assert str(p) in msg and "row 3" in msg and "column 'drawbar_pull_N'" in msg and "'abc'" in msg
    assert (e.value.row, e.value.column) == (3, "drawbar_pull_N")


@pytest.mark.parametrize("slip", ["1.0", "-1.5", "1.2", "nan"])
def test_slip_out_of_range_rejected(tmp_path, slip):
    bad = GOOD_ROW.replace(",0.2,1,", f",{slip},1,")
    p = write_text(tmp_path, HEADER + "\n" + GOOD_ROW + "\n" + bad + "\n")
    with pytest.raises(DataError) as e:
        read_csv(p)
    msg = str(e.value)
    assert str(p) in msg and "row 2" in msg and "column 'slip'" in msg and "[-1, 1)" in msg


def test_slip_minus_one_allowed(tmp_path):
    p = write_text(tmp_path, HEADER + "\n" + GOOD_ROW.replace(",0.2,1,", ",-1,1,") + "\n")
    assert read_csv(p).slip[0] == -1.0


@pytest.mark.parametrize("column,value", [("radius_m", "-0.1"), ("radius_m", "0"), ("width_m", "-0.05"),
                                          ("vertical_load_N", "0.0"), ("grouser_count", "-1"),
                                          ("grouser_height_m", "-0.001"), ("grouser_count", "2.5"),
                                          ("trial", "1.5"), ("radius_m", "")])
def test_bad_geometry_rejected(tmp_path, column, value):
    row = GOOD_ROW.split(",")
    row[REQUIRED_COLUMNS.index(column)] = value
    p = write_text(tmp_path, HEADER + "\n" + ",".join(row) + "\n")
    with pytest.raises(DataError) as e:
        read_csv(p)
    assert str(p) in str(e.value) and "row 1" in str(e.value) and f"column '{column}'" in str(e.value)


def test_wrong_field_count_rejected(tmp_path):
    p = write_text(tmp_path, HEADER + "\n" + GOOD_ROW + ",extra\n")
    with pytest.raises(DataError, match="row 1"):
        read_csv(p)


def test_select_groups_summary():
    ds = WheelDataset.from_columns({
        "wheel_id": ["w"] * 5 + ["v"], "radius_m": 0.1, "width_m": 0.05, "grouser_count": 0.0,
        "grouser_height_m": 0.0, "vertical_load_N": [20.0, 20.04, 20.0, 20.0, 30.0, 20.0],
        "slip": [0.2, 0.2004, 0.2, 0.5, 0.5, 0.2], "trial": [0, 1, 2, 0, 0, 0],
        "drawbar_pull_N": [1.0, 2.0, 4.0, 5.0, 6.0, 7.0], "torque_Nm": [np.nan, 1.0, 3.0, np.nan, 1.0, 1.0],
        "sinkage_m": 0.01, "tag": ["a", "b", "c", "d", "e", "f"]})
    assert len(ds) == 6 and ds["tag"][2] == "c"
    sub = ds.select(ds.slip > 0.3)
    assert len(sub) == 2 and list(sub.extra["tag"]) == ["d", "e"] and sub.source == ds.source
    assert len(ds.select(np.array([5, 0]))) == 2
    keys = [k for k, _ in ds.groups()]
    assert keys == [("v", 20.0, 0.2), ("w", 20.0, 0.2), ("w", 20.0, 0.5), ("w", 30.0, 0.5)]
    assert [list(i) for _, i in ds.groups()] == [[5], [0, 1, 2], [3], [4]]
    assert [k for k, _ in ds.groups(slip_step=0.1, load_step=None)] == [("v", None, 0.2), ("w", None, 0.2),
                                                                         ("w", None, 0.5)]
    s = ds.summary()
    j = 1  # ("w", 20, 0.2): DP 1, 2, 4
    assert s["n_trials"][j] == 3 and s["drawbar_pull_N_n"][j] == 3
    assert s["drawbar_pull_N_mean"][j] == pytest.approx(7 / 3)
    sd = np.std([1.0, 2.0, 4.0], ddof=1)
    assert s["drawbar_pull_N_std"][j] == pytest.approx(sd)
    assert s["drawbar_pull_N_ci95"][j] == pytest.approx(4.302653 * sd / math.sqrt(3))
    assert s["torque_Nm_n"][j] == 2 and s["torque_Nm_mean"][j] == pytest.approx(2.0)  # NaN left out
    assert s["torque_Nm_ci95"][j] == pytest.approx(12.706205 * np.std([1.0, 3.0], ddof=1) / math.sqrt(2))
    assert math.isnan(s["drawbar_pull_N_std"][0]) and math.isnan(s["drawbar_pull_N_ci95"][0])
    assert math.isnan(s["torque_Nm_mean"][2]) and s["torque_Nm_n"][2] == 0
    with pytest.raises(ValueError):
        ds.select(np.array([True, False]))


def test_arrays_are_read_only():
    ds = make_ds()
    with pytest.raises(ValueError):
        ds.slip[0] = 0.0


def test_concat_fills_missing_extras():
    a = make_ds(3)
    b = WheelDataset(**{c: getattr(make_ds(2, seed=1), c) for c in REQUIRED_COLUMNS})
    c = concat([a, b])
    assert len(c) == 5 and list(c.extra["source"][3:]) == ["", ""] and np.isnan(c.extra["slip_angle_rad"][3:]).all()


def test_t_quantile_matches_scipy():
    stats = pytest.importorskip("scipy.stats")
    for dof in list(range(1, 41)) + [50, 100, 1000, 10**6]:
        assert t_quantile_975(dof) == pytest.approx(stats.t.ppf(0.975, dof), abs=1e-6)


# ---------------------------------------------------------------------- loaders (real data)
# Means per slip level at slip angle 0 as quoted in the project physics reference (checked against the raw
# files in test_cmu_reference_means, which derives every level from them independently):
# slip -> (DP grouser, DP smooth) [N], (sinkage grouser, sinkage smooth) [mm]
CMU_REF = {
    -1.0: ((-38.9, -38.8), (49.2, 50.3)),
    0.0: ((-1.32, -1.34), (15.6, 14.4)),
    0.5: ((2.80, 0.97), (25.4, 22.7)),
    0.9: ((4.76, 1.51), (42.1, 25.7)),
}


@pytest.fixture(scope="module")
def cmu(shared_data):
    d = shared_data / "cmu-3d-terramechanics"
    return {w: load_cmu(d / f"all_{w}_data.csv", w) for w in ("grouser", "smooth")}


def _raw_cmu_means(path):
    """Per-set-point means at slip angle 0 straight from the raw CSV (the csv module, not the loader), a set
    point being one commanded rim speed Vry [mm/s]: (mean measured slip, drawbar pull = -avg_Fy [N], sinkage =
    -avg_Z [mm], trials) in the authors' model frame."""
    import csv
    groups: dict = {}
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            if float(r["beta"]) != 0.0:
                continue
            groups.setdefault(float(r["Vry"]), []).append((float(r["slip"]), -float(r["avg_Fy"]), -float(r["avg_Z"])))
    return {k: tuple(float(np.mean([row[i] for row in v])) for i in range(3)) + (len(v),) for k, v in groups.items()}


@pytest.mark.parametrize("k,wheel", [(0, "grouser"), (1, "smooth")])
def test_cmu_reference_means(cmu, shared_data, k, wheel):
    """Per set point, the loader's rows average to the means taken from the raw file independently; the four
    levels quoted in the physics reference (CMU_REF) agree with the raw file."""
    ds = cmu[wheel]
    assert len(ds) == 27 and np.all(ds.extra["slip_angle_rad"] == 0.0)
    raw = _raw_cmu_means(shared_data / "cmu-3d-terramechanics" / f"all_{wheel}_data.csv")
    vry = np.round(ds.extra["rim_speed_cmd_m_s"] * 1e3, 9)
    assert sorted(set(vry)) == sorted(raw)
    for v, (slip, dp, z, n) in raw.items():
        m = vry == v
        assert m.sum() == n == 3
        assert np.mean(ds.slip[m]) == pytest.approx(slip, rel=1e-12, abs=1e-15)
        assert np.mean(ds.drawbar_pull_N[m]) == pytest.approx(dp, rel=1e-12, abs=1e-12), (wheel, v)
        assert np.mean(ds.sinkage_m[m]) * 1e3 == pytest.approx(z, rel=1e-12), (wheel, v)
    for slip, (dp, z) in CMU_REF.items():
        r_slip, r_dp, r_z, _ = min(raw.values(), key=lambda t: abs(t[0] - slip))
        assert abs(r_slip - slip) < 0.01
        assert r_dp == pytest.approx(dp[k], abs=0.05) and r_z == pytest.approx(z[k], abs=0.2), (wheel, slip)


def test_cmu_columns_units_and_signs(cmu, shared_data):
    g = cmu["grouser"]
    assert set(g.wheel_id) == {"cmu_k10_grouser"} and set(cmu["smooth"].wheel_id) == {"cmu_k10_smooth"}
    assert np.all(g.radius_m == 0.058) and np.all(g.width_m == 0.05) and np.all(g.grouser_height_m == 0.005)
    assert np.isnan(g.grouser_count).all() and np.all(cmu["smooth"].grouser_count == 0)
    assert np.isnan(g.torque_Nm).all()
    assert np.all((g.vertical_load_N > 15) & (g.vertical_load_N < 30))  # N, measured per trial
    assert np.all((g.sinkage_m > 0.005) & (g.sinkage_m < 0.06))  # metres, positive down
    assert np.all(g.drawbar_pull_N[g.slip == -1.0] < -30)  # locked wheel: resistance, DP < 0
    assert set(np.unique(g.trial)) <= {1, 2, 3}
    full = load_cmu(shared_data / "cmu-3d-terramechanics" / "all_grouser_data.csv", "grouser",
                    slip_angle_zero_only=False, grouser_count=20)
    assert len(full) == 189 and np.all(full.grouser_count == 20)
    assert np.allclose(np.unique(np.rad2deg(full.extra["slip_angle_rad"])), [0, 15, 30, 45, 60, 75, 90])
    assert np.array_equal(np.sort(full.extra["record_index"]), np.arange(189.0))
    with pytest.raises(ValueError):
        load_cmu(shared_data / "cmu-3d-terramechanics" / "all_grouser_data.csv", "smooth")


def test_cmu_slip_levels_follow_the_measured_slip(cmu):
    """``summary(slip_step=0.05, load_step=None)`` groups the CMU trials by measured slip. Every commanded
    set point (Vry) is one level except the grousered wheel's Vry = 12 mm/s: its rim ran at 12.0 mm/s in one
    trial (slip 0.168) and at 13.0 mm/s in the other two (0.230, 0.232; the smooth wheel's three too), and
    that trial pulls and sinks less, so it is another operating point, not scatter of one. The fitting's own
    slip levels (gap clustering) make the same partition."""
    from rcast_jax.fitting.data import slip_levels
    for wheel, ds in cmu.items():
        vry = np.round(ds.extra["rim_speed_cmd_m_s"] * 1e3, 9)
        groups = ds.groups(slip_step=0.05, load_step=None)
        assert all(len(set(vry[i])) == 1 for _, i in groups)  # a level never mixes set points
        levels_of = {v: sum(bool(np.any(vry[i] == v)) for _, i in groups) for v in set(vry)}
        assert {v for v, n in levels_of.items() if n > 1} == ({12.0} if wheel == "grouser" else set()), wheel
        lv = slip_levels(ds)
        assert sorted(tuple(i) for _, i in groups) == sorted(tuple(np.flatnonzero(lv.index == k))
                                                             for k in range(len(lv)))
        sm = ds.summary(slip_step=0.05, load_step=None)
        assert len(sm["slip"]) == len(groups) == (10 if wheel == "grouser" else 9)
    g = cmu["grouser"]
    m = np.flatnonzero(np.round(g.extra["rim_speed_cmd_m_s"] * 1e3, 9) == 12.0)
    m = m[np.argsort(g.slip[m])]
    assert g.slip[m[0]] == pytest.approx(0.168, abs=1e-3) and np.all(np.abs(g.slip[m[1:]] - 0.231) < 2e-3)
    assert np.all(g.drawbar_pull_N[m[0]] < g.drawbar_pull_N[m[1:]]) and np.all(g.sinkage_m[m[0]] < g.sinkage_m[m[1:]])
    sm = g.summary(slip_step=0.05, load_step=None)
    assert list(sm["n_trials"][np.isin(sm["slip"], [0.15, 0.25])]) == [1, 2]


def test_roverdevkit_loader(shared_data):
    p = shared_data / "roverdevkit-digitised" / "validation_single_wheel_experiments.csv"
    ds = load_roverdevkit(p)
    assert len(ds) == 27
    counts = {s: int(np.sum(ds.extra["source"] == s)) for s in np.unique(ds.extra["source"])}
    assert counts == {"ding2011": 12, "wang_han_2016_kls1": 10, "hurrell2025_rashid1": 5}
    for src, n in counts.items():
        assert len(load_roverdevkit(p, source=src)) == n
    assert len(load_roverdevkit(p, source="wang_han")) == 10
    with pytest.raises(ValueError, match="ding2011"):
        load_roverdevkit(p, source="nope")
    assert np.all((ds.slip >= 0) & (ds.slip <= 0.6))
    # metres: radii 85-157 mm, widths 50-165 mm, sinkage < 3 cm, grousers <= 2 cm
    assert np.all((ds.radius_m > 0.05) & (ds.radius_m < 0.2)) and np.all((ds.width_m > 0.05) & (ds.width_m < 0.2))
    assert np.all((ds.sinkage_m > 0) & (ds.sinkage_m < 0.03)) and np.all(ds.grouser_height_m <= 0.02)
    h = ds.extra["source"] == "hurrell2025_rashid1"
    assert np.isnan(ds.torque_Nm[h]).all() and np.isfinite(ds.torque_Nm[~h]).all()
    assert set(ds.wheel_id) == {"ding2011_smooth_w80", "ding2011_lug10_w80", "kls1_smooth_w59",
                                "kls1_lug10_w59", "rashid1_fjs1_w24"}
    assert np.all(ds.trial == 0)
    assert {"soil_simulant", "source", "citation"} <= set(ds.extra)
    ding = load_roverdevkit(p, source="ding2011")
    lug = ding.select(ding.wheel_id == "ding2011_lug10_w80")
    assert np.all(lug.grouser_count == 30) and np.all(lug.grouser_height_m == 0.010)
    assert np.all(lug.radius_m == 0.15735)


@pytest.mark.parametrize("kind,rel,kw", [
    ("cmu", "cmu-3d-terramechanics/all_smooth_data.csv", {"wheel": "smooth"}),
    ("roverdevkit", "roverdevkit-digitised/validation_single_wheel_experiments.csv", {"source": "hurrell2025_rashid1"}),
])
def test_convert_writes_standard_csv_with_provenance(shared_data, tmp_path, kind, rel, kw):
    src = shared_data / rel
    ds = convert(kind, src, tmp_path / "out.csv", **kw)
    back = read_csv(tmp_path / "out.csv")
    assert_same(ds, back)
    assert back.meta["source_file"] == str(src.resolve()) and back.meta["loader"].endswith(
        {"cmu": "load_cmu", "roverdevkit": "load_roverdevkit"}[kind])
    for k, v in kw.items():
        assert f'"{k}": "{v}"' in back.meta["filters"]
    assert len(back.meta["source_sha256"]) == 64


def test_default_paths(monkeypatch, tmp_path):
    monkeypatch.setenv("RCAST_SHARED_DATA", str(tmp_path))
    p = default_paths()
    assert p["root"] == tmp_path and p["cmu_smooth"] == tmp_path / "cmu-3d-terramechanics" / "all_smooth_data.csv"
    monkeypatch.delenv("RCAST_SHARED_DATA")
    from pathlib import Path

    import rcast_jax.wheeldata.loaders as L
    assert default_paths()["root"] == Path(L.__file__).resolve().parents[2].parent / "shared" / "data"
