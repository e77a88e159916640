"""Design engine: batched variants equal single builds, scenario registry, divergence flags, sweep files,
resumable sharded sweeps, multi-device sharding, samplers, ranking report."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from rcast_jax import terrain as terrain_lib
from rcast_jax.chassis import load_chassis
from rcast_jax.contact import Coulomb, RigidPenalty
from rcast_jax.core.errors import ConfigError
from rcast_jax.design import sampling
from rcast_jax.design.sweepfile import load_sweep
from rcast_jax.scenarios import registry
from rcast_jax.scenarios.rover_runs import DriveSettings, Env, gravity_vector, initial_pose, make_kernel, stack_envs
from rcast_jax.terramechanics import load_soil

RANK_PROMOTION = "allow"  # MJX internals broadcast implicitly
REPO = Path(__file__).resolve().parents[1]
RIGID = RigidPenalty(stiffness=jnp.asarray(2e5), damping=jnp.asarray(1.5e3),
                     tangential=Coulomb(mu=jnp.asarray(0.7), v_smooth=jnp.asarray(0.02)))
SHORT = DriveSettings(dt=5e-4, duration=0.15, average_time=0.05, rim_speed=0.2)


def _env(cfg, layout, terr=None):
    q0 = initial_pose(cfg, layout, 0.0, 0.0, depth=0.0005)
    return Env(params=cfg.params(), ground=RIGID, terrain=terr or terrain_lib.flat(0.0),
               gravity=jnp.asarray(gravity_vector(cfg.gravity, 0.1)), slip=jnp.asarray(0.0), q0=jnp.asarray(q0))


@pytest.mark.parametrize("family", ["rb_val", "three_bogie"])
def test_batched_variants_equal_single_builds(family):
    """Each variant in one compiled batch (model fields rebuilt in JAX) equals the variant compiled alone."""
    base = load_chassis(family)
    if family == "rb_val":
        variants = [base, base.replace(wheel_radius=0.15, bogie_pivot=(0.24, -0.12), body_mass=31.0),
                    base.replace(rear_wheel=(-0.55, -0.32), wheel_width=0.14, rocker_mass=4.5, track=0.9)]
    else:
        variants = [base, base.replace(wheel_radius=0.14, side_pivot=(0.22, -0.06), leg_length=0.24),
                    base.replace(rear_mass=5.0, rear_leg=(0.02, -0.07), wheel_mass=2.0)]
    run, rover0, _ = make_kernel(base, SHORT)
    batched, _ = run(stack_envs([_env(c, rover0.layout) for c in variants]))
    for i, cfg in enumerate(variants):
        run_i, rover_i, _ = make_kernel(cfg, SHORT)
        alone, _ = run_i(stack_envs([_env(cfg, rover_i.layout)]))
        for k in ("final_x_m", "final_z_m", "rear_x_m", "speed_m_s"):
            np.testing.assert_allclose(np.asarray(batched[k])[i], np.asarray(alone[k])[0], rtol=1e-9, atol=1e-11,
                                       err_msg=f"{family} variant {i} {k}")


def test_divergence_is_flagged_and_does_not_poison_the_batch():
    """One environment with an absurd soil (sinks past 0.8 r) is flagged; its neighbours are unaffected."""
    from rcast_jax.contact.soil import SoilContact
    from rcast_jax.scenarios.mobility import SOIL_SPEC, tread
    cfg = load_chassis("rb_val")
    run, rover0, _ = make_kernel(cfg, DriveSettings(dt=5e-4, duration=0.6, average_time=0.1))
    good = load_soil("lete_sand").replace(name="soil")
    mush = good.set(k_phi=jnp.asarray(50.0), k_c=jnp.asarray(0.0), cohesion=jnp.asarray(0.0)).replace(name="soil")

    def env(soil):
        e = _env(cfg, rover0.layout)
        return e.replace(ground=SoilContact(soil=soil, wheel=tread(cfg), damping=jnp.asarray(300.0), spec=SOIL_SPEC),
                         gravity=jnp.asarray(gravity_vector(cfg.gravity)))

    out_all, _ = run(stack_envs([env(good), env(mush), env(good)]))
    out_one, _ = run(stack_envs([env(good), env(good), env(good)]))
    flags = np.asarray(out_all["flag"])
    assert flags[1] == 2 and flags[0] == 0 and flags[2] == 0
    np.testing.assert_array_equal(np.asarray(out_all["final_x_m"])[[0, 2]], np.asarray(out_one["final_x_m"])[[0, 2]])


REG_PARAMS = {"step_descent": {"points": 5, "step_height_m": 0.06}, "slope_climb": {"angles": 2, "duration_s": 0.5},
              "step_climb": {"heights": 2, "duration_s": 0.5}, "flat_drive": {"duration_s": 0.5},
              "drawbar_pull": {"duration_s": 0.5}, "single_wheel_testbed": {"slips": 3}, "tipover": {},
              "step_quasistatic": {"height_m": 0.1, "points": 10}}


@pytest.mark.parametrize("name", registry.names())
def test_every_registry_scenario_runs(name):
    sc = registry.get(name)
    assert name in REG_PARAMS, f"add quick parameters for the new scenario {name!r} to REG_PARAMS"
    res = sc.run(load_chassis("rb_val"), load_soil("dry_sand") if sc.needs_soil else None, REG_PARAMS[name])
    assert res.flag is None, res.flag
    assert res.metrics and all(np.isfinite(v) for v in res.metrics.values()), res.metrics
    t = np.asarray(res.series["t"])
    for k, v in res.series.items():
        assert np.asarray(v).shape[0] == t.shape[0], k
    if res.frames is not None:
        assert res.frames["body_xyz"].shape[0] == len(res.frames["t"])
    if sc.params:
        with pytest.raises(ConfigError, match="is out of range"):
            sc.validate({sc.params[0].name: sc.params[0].hi * 10 + 1})
    else:
        assert sc.validate({}) == {}
    with pytest.raises(ConfigError, match="is not a parameter"):
        sc.validate({"no_such_parameter": 1.0})


def test_tipover_matches_hand_geometry():
    """Flat ground, symmetric rover: lateral tip angle = atan(half track / COM height)."""
    from rcast_jax.scenarios.mobility import tipover_angles
    cfg = load_chassis("rb_val")
    t = tipover_angles(cfg)
    m = cfg.total_mass
    # COM height above the wheel contact line, by hand: masses at their flat-pose heights (pose angles are 0)
    z0 = 0.30 + cfg.wheel_radius  # rocker pivot above ground
    zc = (cfg.body_mass * (z0 + 0.10) + 2 * cfg.rocker_mass * (z0 - 0.12) + 2 * cfg.bogie_mass * (z0 - 0.15 - 0.08)
          + 6 * cfg.wheel_mass * cfg.wheel_radius) / m
    assert t["com_height_m"] == pytest.approx(zc, rel=1e-9)
    assert t["tipover_lateral_deg"] == pytest.approx(np.degrees(np.arctan2(0.4, zc)), rel=1e-9)


def test_samplers():
    from scipy.stats import qmc
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = qmc.Sobol(16, scramble=False).random(513)[1:]
    np.testing.assert_array_equal(sampling.sobol(512, 16), ref)
    u = sampling.latin_hypercube(50, 3, np.random.default_rng(0))
    for d in range(3):  # one point per stratum in every dimension
        assert sorted(np.floor(u[:, d] * 50).astype(int)) == list(range(50))
    g = sampling.grid([3, 2])
    assert g.shape == (6, 2) and set(g[:, 0]) == {0.0, 0.5, 1.0}


SWEEP = """
name = "t"
chassis = "rb_val"
samples = 6
sampling = "lhs"
seed = 3
shard_size = 2
soils = ["dry_sand"]
scenarios = ["tipover", "flat_drive"]
[parameters]
wheel_radius = [0.10, 0.15]
"bogie_pivot.x" = [0.15, 0.25]
[scenario.flat_drive]
duration_s = 0.3
"""


@pytest.mark.parametrize("edit,needle", [
    (('sampling = "lhs"', 'sampling = "magic"'), "key 'sampling' = 'magic' is not allowed"),
    (('"bogie_pivot.x"', '"bogie_pivot.q"'), "needs a component"),
    (("wheel_radius = [0.10, 0.15]", "wheel_radius = [0.2, 0.1]"), "not an increasing range"),
    (('soils = ["dry_sand"]', 'soils = ["moon_cheese"]'), "moon_cheese"),
    (('scenarios = ["tipover", "flat_drive"]', 'scenarios = ["teleport"]'), "teleport"),
    (("duration_s = 0.3", "duration_s = 1e6"), "[scenario.flat_drive]"),
    (("samples = 6", "samples = 6\nshards = 2"), "key 'shards' is not a known key"),
])
def test_bad_sweep_files_fail_before_compute(tmp_path, edit, needle):
    p = tmp_path / "bad.toml"
    p.write_text(SWEEP.replace(*edit))
    with pytest.raises(ConfigError) as ei:
        load_sweep(p)
    assert needle in str(ei.value) and str(p) in str(ei.value)


def test_sweep_is_resumable_and_every_row_appears_once(tmp_path):
    from rcast_jax.cli.main import main as rcast
    import pyarrow.parquet as pq
    sw = tmp_path / "s.toml"
    sw.write_text(SWEEP)
    out = tmp_path / "out"
    assert rcast(["sweep", str(sw), "--out", str(out), "--max-shards", "1"]) == 0  # "killed" after one shard
    assert not (out / "results.parquet").exists()
    (out / "shards" / "shard_00001.parquet.tmp").write_text("half-written")  # a shard killed mid-write
    assert rcast(["sweep", str(sw), "--out", str(out)]) == 0  # resumed
    t = pq.read_table(out / "results.parquet").to_pydict()
    keys = list(zip(t["variant_id"], t["soil"]))
    assert sorted(keys) == [(i, "dry_sand") for i in range(6)]
    man = json.loads((out / "manifest.json").read_text())
    assert man["n_shards"] == 3 and man["seed"] == 3 and "jax" in man["provenance"]
    # a different sweep into the same directory is refused
    sw2 = tmp_path / "s2.toml"
    sw2.write_text(SWEEP.replace("seed = 3", "seed = 4"))
    assert rcast(["sweep", str(sw2), "--out", str(out)]) == 2
    # the ranking report renders
    rep = tmp_path / "rep"
    assert rcast(["rank", str(out), "--out", str(rep), "--top", "2"]) == 0
    html = (rep / "report.html").read_text()
    assert "Ranked designs" in html and "Pareto" in html
    _render_in_chromium(rep / "report.html", tmp_path / "render_check.png")  # tests write only to tmp


def _render_in_chromium(html: Path, png: Path):
    pw = pytest.importorskip("playwright.sync_api")
    if not Path("/usr/bin/chromium").exists():
        pytest.skip("no /usr/bin/chromium")
    import tempfile
    with pw.sync_playwright() as p, tempfile.TemporaryDirectory() as prof:
        ctx = p.chromium.launch_persistent_context(
            prof, executable_path="/usr/bin/chromium", headless=True,
            args=["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"])
        page = ctx.new_page()
        page.goto(html.resolve().as_uri())
        assert page.locator("h1").first.inner_text().startswith("Ranking report")
        assert page.locator("img").count() >= 1
        png.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(png), full_page=False)
        ctx.close()


def test_multi_device_sharding_on_fake_cpu_devices(tmp_path):
    """The batch split over 4 fake host devices gives the single-device numbers."""
    script = textwrap.dedent("""
        import os, sys, json
        import jax
        jax.config.update("jax_enable_x64", True)
        import numpy as np
        from rcast_jax.chassis import load_chassis
        from rcast_jax.terramechanics import load_soil
        from rcast_jax.scenarios import mobility
        from rcast_jax.scenarios.rover_runs import DriveSettings
        cfg = load_chassis("rb_val")
        cfgs = [cfg, cfg.replace(wheel_radius=0.14), cfg.replace(body_mass=33.0)]
        res = mobility.batch_flat_drive(cfgs, [load_soil("dry_sand"), load_soil("clay")],
                                        settings=DriveSettings(dt=5e-4, duration=0.3, average_time=0.1))[0]
        print(json.dumps({"n": jax.local_device_count(), "speed": np.asarray(res["speed_m_s"]).tolist()}))
    """)
    outs = []
    for n in (1, 4):
        env = dict(os.environ, XLA_FLAGS=f"--xla_force_host_platform_device_count={n}", JAX_PLATFORMS="cpu")
        r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, cwd=REPO,
                           timeout=600)
        assert r.returncode == 0, r.stderr[-2000:]
        outs.append(json.loads(r.stdout.strip().splitlines()[-1]))
    assert outs[0]["n"] == 1 and outs[1]["n"] == 4
    np.testing.assert_allclose(outs[1]["speed"], outs[0]["speed"], rtol=1e-10)


@pytest.mark.slow
def test_locked_three_bogie_step_descent_matches_quasistatic(tmp_path):
    """Paper Figs. 4-5: the three-bogie concept with pivots welded against the rocker-bogie analysis."""
    from rcast_jax.scenarios import step_descent
    cfg = load_chassis("three_bogie_locked")
    res = step_descent.run(cfg, step_descent.StepDescentSettings())
    assert np.max(np.abs(res.mu_dynamic - res.mu_quasistatic)) < 0.01


FAULT_SWEEP = """
name = "fault"
chassis = "rb_val"
samples = 11
sampling = "sobol"
seed = 1
shard_size = 2
soils = ["dry_sand", "lunar_soil"]
scenarios = ["step_climb", "flat_drive", "tipover"]
[parameters]
wheel_radius = [0.10, 0.15]
"bogie_pivot.x" = [0.15, 0.25]
body_mass = [30.0, 50.0]
[scenario.step_climb]
heights = 2
max_height_over_diameter = 0.6
resolution_over_diameter = 0.1
duration_s = 0.5
[scenario.flat_drive]
duration_s = 0.2
"""


def test_sweep_killed_at_five_random_points_resumes_to_the_same_rows(tmp_path):
    """SIGKILL at 5 seeded random pipeline checkpoints (after a dispatch, a fetch, a temporary shard file, a
    rename), a resume after each: every (variant, soil) row exactly once, values equal to an uninterrupted
    run's (issue 12, item 4)."""
    import pyarrow.parquet as pq
    sw = tmp_path / "fault.toml"
    sw.write_text(FAULT_SWEEP)
    env = dict(os.environ, RCAST_PROGRESS="0", JAX_COMPILATION_CACHE_DIR=str(tmp_path / "xla_cache"),
               JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0", JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES="0")
    cmd = [sys.executable, "-m", "rcast_jax.cli.main", "sweep", str(sw)]

    def run(out, kill_at=None):
        e = dict(env, **({"RCAST_SWEEP_KILL_AT": str(kill_at)} if kill_at else {}))
        return subprocess.run(cmd + ["--out", str(out)], env=e, cwd=REPO, capture_output=True, text=True, timeout=900)

    ref = run(tmp_path / "ref")
    assert ref.returncode == 0, ref.stderr[-2000:]
    rng = np.random.default_rng(12)
    out = tmp_path / "killed"
    kills = 0
    for k in rng.integers(2, 9, size=5):  # 6 shards x 4 checkpoints; each run counts its own from 1
        r = run(out, int(k))
        assert r.returncode == -9, (k, r.returncode, r.stderr[-2000:])  # killed, not finished
        kills += 1
        assert not (out / "results.parquet").exists()
    r = run(out)
    assert r.returncode == 0, r.stderr[-2000:]
    a = pq.read_table(tmp_path / "ref" / "results.parquet").to_pydict()
    b = pq.read_table(out / "results.parquet").to_pydict()
    keys = list(zip(b["variant_id"], b["soil"]))
    assert sorted(keys) == sorted((i, s) for i in range(11) for s in ("dry_sand", "lunar_soil"))
    assert len(set(keys)) == len(keys) and kills == 5
    assert a.keys() == b.keys()
    for c in a:
        x, y = np.asarray(a[c]), np.asarray(b[c])
        if x.dtype.kind == "f":
            np.testing.assert_array_equal(x, y, err_msg=c)
        else:
            assert list(x) == list(y), c


def test_pareto_layers_equal_brute_force_non_dominated_sorting():
    """The blocked front search against the textbook definition (a row is in layer k if no row of layers
    >= k dominates it), with ties and NaN; ``min_ranked`` peels only the leading layers."""
    from rcast_jax.design.ranking import pareto_layers

    def brute(obj):
        x = np.where(np.isnan(obj), -np.inf, obj)
        layer = np.full(len(x), -1)
        rest = list(range(len(x)))
        k = 0
        while rest:
            front = [i for i in rest if not any(np.all(x[j] >= x[i]) and np.any(x[j] > x[i]) for j in rest)]
            for i in front:
                layer[i] = k
            rest = [i for i in rest if i not in front]
            k += 1
        return layer

    rng = np.random.default_rng(5)
    for n, k in ((400, 2), (300, 3), (5000, 3)):
        x = np.round(rng.random((n, k)) * 6) / 6  # many ties
        x[rng.random((n, k)) < 0.02] = np.nan
        got = pareto_layers(x)
        if n <= 400:
            np.testing.assert_array_equal(got, brute(x))
        part = pareto_layers(x, min_ranked=50)
        last = part.max()
        assert np.all(part[got < last] == got[got < last]) and np.all(part[got >= last] == last)
        assert np.sum(part < last) >= 50 or last == got.max()


def test_distributed_sweep_with_two_cpu_processes_equals_one_process(tmp_path):
    """The multi-host path run for real on this machine (issue 17): two processes joined by
    jax.distributed (coordinator on the loopback, explicit process ids) take shards k, k + 2, ...; every row
    appears exactly once and the values equal a single-process run's."""
    import socket
    import pyarrow.parquet as pq
    sw = tmp_path / "d.toml"
    sw.write_text(SWEEP.replace("samples = 6", "samples = 9").replace("shard_size = 2", "shard_size = 2"))
    env = dict(os.environ, RCAST_PROGRESS="0", JAX_PLATFORMS="cpu")
    with socket.socket() as s_:
        s_.bind(("127.0.0.1", 0))
        port = s_.getsockname()[1]
    cmd = [sys.executable, "-m", "rcast_jax.cli.main", "sweep", str(sw)]
    procs = [subprocess.Popen(cmd + ["--out", str(tmp_path / "multi"), "--distributed", "--coordinator",
                                     f"127.0.0.1:{port}", "--num-processes", "2", "--process-id", str(k)],
                              env=env, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for k in (0, 1)]
    outs = [p.communicate(timeout=900) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-1500:] for o in outs]
    r = subprocess.run(cmd + ["--out", str(tmp_path / "single")], env=env, cwd=REPO, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-1500:]
    a = pq.read_table(tmp_path / "single" / "results.parquet").to_pydict()
    b = pq.read_table(tmp_path / "multi" / "results.parquet").to_pydict()
    keys = list(zip(b["variant_id"], b["soil"]))
    assert sorted(keys) == [(i, "dry_sand") for i in range(9)] and len(set(keys)) == len(keys)
    for c in a:
        if np.asarray(a[c]).dtype.kind == "f":
            np.testing.assert_array_equal(np.asarray(a[c]), np.asarray(b[c]), err_msg=c)
        else:
            assert list(a[c]) == list(b[c]), c
    timing = sorted(p.name for p in (tmp_path / "multi").glob("timing*.json"))
    assert timing == ["timing_process0.json", "timing_process1.json"]
    ran = [len(json.loads((tmp_path / "multi" / t).read_text())["runs"][0]["shards"]) for t in timing]
    assert ran == [3, 2]  # shards 0, 2, 4 and 1, 3
