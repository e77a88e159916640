"""Gradient-based chassis optimisation (``rcast optimize``), float64 on the CPU.

References: the numpy quasi-static analysis (float64, cubic roots by numpy) for the JAX quasi-static step
friction; central differences of the objective columns for every objective's gradient; a constrained
optimum located independently (C MuJoCo kinematics of the per-variant configs + brentq) for the optimiser.
"""
from __future__ import annotations

import json
import tomllib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rcast_jax.analysis import quasistatic, quasistatic_xp
from rcast_jax.chassis import chassis_from_dict, load_chassis
from rcast_jax.chassis.variants import VariantSpace
from rcast_jax.cli.main import main as rcast
from rcast_jax.core.errors import ConfigError
from rcast_jax.design import optimize as opt
from rcast_jax.design.sampling import sample
from rcast_jax.design.sweepfile import load_sweep
from rcast_jax.scenarios import mobility
from tests.optional import LazyModule

RANK_PROMOTION = "allow"  # the rollout objectives step MJX, whose internals broadcast implicitly
scipy_optimize = LazyModule("scipy.optimize")
RB_SPACE = (("wheel_radius", 0.09, 0.16), ("rear_wheel.x", -0.60, -0.40), ("rear_wheel.z", -0.35, -0.25),
            ("bogie_pivot.x", 0.10, 0.30), ("bogie_pivot.z", -0.20, -0.10), ("middle_wheel.x", -0.28, -0.16),
            ("front_wheel.x", 0.18, 0.32), ("body_mass", 30.0, 50.0))


def _rows(space_def, n, seed=3):
    lo = np.array([p[1] for p in space_def])
    hi = np.array([p[2] for p in space_def])
    return lo + (hi - lo) * sample("sobol", n, len(space_def), seed)


def test_quasistatic_xp_equals_the_numpy_analysis_with_gradients_by_central_differences():
    """Random rocker-bogie variants: JAX step-climb friction = numpy analysis to 1e-9 (every valid variant,
    four step heights), the general solve at random heights and contact angles too; the gradient with
    respect to the geometry, masses and radius equals central differences of the numpy analysis."""
    with jax.numpy_rank_promotion("raise"):  # our own array code broadcasts explicitly
        _check_quasistatic_xp()


def _check_quasistatic_xp():
    base = load_chassis("rb_val")
    space = VariantSpace(base, tuple(p[0] for p in RB_SPACE))
    rows = _rows(RB_SPACE, 24)
    codes = np.asarray(jax.vmap(space.reason_code)(jnp.asarray(rows)))
    rows = rows[codes == 0]
    assert len(rows) >= 12
    f = jax.jit(jax.vmap(lambda r, h: quasistatic_xp.step_climb_mu_needed(space.params(r), base.gravity, h),
                         in_axes=(0, None)))
    for h in (0.05, 0.12, 0.2, 0.3):
        got = np.asarray(f(jnp.asarray(rows), h))
        ref = np.array([mobility.step_climb_mu_needed(space.config(r), h) for r in rows])
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9, err_msg=f"height {h}")
    rng = np.random.default_rng(0)
    solve = jax.jit(lambda p, hts, al: quasistatic_xp.solve(p, base.gravity, hts, al))
    for r in rows[:6]:
        cfg = space.config(r)
        hts = rng.uniform(0.0, 0.15, 3)
        al = rng.uniform(0.0, 0.9, 3)
        ref = quasistatic.solve(cfg, hts, al)
        mu, normal, ok = solve(space.params(jnp.asarray(r)), jnp.asarray(hts), jnp.asarray(al))
        assert bool(ok)
        assert abs(float(mu) - ref.mu) < 1e-9
        np.testing.assert_allclose(np.asarray(normal), ref.normal, atol=1e-7)
    g = jax.jit(jax.grad(lambda r: quasistatic_xp.step_climb_mu_needed(space.params(r), base.gravity, 0.2)))
    eps = 1e-6
    for r in rows[:3]:
        grad = np.asarray(g(jnp.asarray(r)))
        for k in range(len(r)):
            up, dn = r.copy(), r.copy()
            up[k] += eps
            dn[k] -= eps
            fd = (mobility.step_climb_mu_needed(space.config(up), 0.2)
                  - mobility.step_climb_mu_needed(space.config(dn), 0.2)) / (2 * eps)
            assert abs(grad[k] - fd) <= 1e-6 * max(1.0, abs(fd)), (RB_SPACE[k][0], grad[k], fd)


def _sweep_file(tmp_path, body: str, name="t"):
    p = tmp_path / f"{name}.toml"
    p.write_text(f'name = "{name}"\nchassis = "rb_val"\nsamples = 8\nseed = 0\n' + body)
    return p


OBJ_BODY = """soils = ["lete_sand"]
scenarios = ["drawbar_pull", "flat_drive", "tipover", "step_quasistatic"]
[parameters]
wheel_radius = [0.10, 0.15]
"bogie_pivot.x" = [0.15, 0.25]
body_mass = [30.0, 50.0]
grousers = [6, 14]
grouser_height = [0.002, 0.008]
[scenario.drawbar_pull]
slip = 0.2
duration_s = 0.2
[scenario.flat_drive]
duration_s = 0.2
[optimize]
objective = "drawbar_pull.drawbar_pull_over_weight:max"
"""


@pytest.mark.slow
def test_every_objective_gradient_matches_central_differences(tmp_path):
    """Every metric column an objective or constraint may read (drawbar pull, drive speed, slip, sinkage,
    power, cost of transport, tip-over angles, COM height, ground clearance, wheelbase, stowed envelope, step
    friction, mass): reverse-mode gradients
    with respect to the parameter row (grouser count relaxed) equal central differences, float64."""
    spec = load_sweep(_sweep_file(tmp_path, OBJ_BODY))
    cols_all = ["drawbar_pull.drawbar_pull_N", "drawbar_pull.drawbar_pull_over_weight", "drawbar_pull.sinkage_m",
                "flat_drive.speed_m_s", "flat_drive.slip", "flat_drive.sinkage_m", "flat_drive.power_W",
                "flat_drive.cost_of_transport", "tipover.tipover_lateral_deg", "tipover.tipover_longitudinal_deg",
                "tipover.com_height_m", "tipover.ground_clearance_m", "tipover.wheelbase_m", "tipover.stowed_length_m",
                "tipover.stowed_height_m", "step_quasistatic.mu_needed", "mass_kg"]
    spec = spec.__class__(**{**spec.__dict__, "optimize": spec.optimize.__class__(
        **{**spec.optimize.__dict__, "objective": tuple((c, 1.0) for c in cols_all)})})
    prob = opt.make_problem(spec, relax=True)
    from rcast_jax.scenarios.arrays import soil_table
    from rcast_jax.terramechanics import load_soil
    soils = soil_table([load_soil("lete_sand")])

    def vec(rows):
        c = opt.columns(prob, rows, soils)
        return jnp.stack([c[k] for k in cols_all], axis=-1)

    row = np.array([0.125, 0.2, 40.0, 10.3, 0.005])
    jac = np.asarray(jax.jit(jax.jacrev(lambda r: vec(r[None])[0]))(jnp.asarray(row)))
    eps = np.array([1e-6, 1e-6, 1e-4, 1e-5, 1e-7])
    pts = np.concatenate([row + np.diag(eps), row - np.diag(eps)])
    vals = np.asarray(jax.jit(vec)(jnp.asarray(pts)))
    fd = ((vals[:5] - vals[5:]) / (2 * eps[:, None])).T  # (columns, params)
    assert np.all(np.isfinite(jac)) and np.all(np.isfinite(fd))
    scale = np.maximum(np.abs(fd), 1e-3 * np.max(np.abs(fd), axis=1, keepdims=True) + 1e-12)
    err = np.abs(jac - fd) / scale
    worst = np.unravel_index(np.argmax(err), err.shape)
    assert err.max() < 1e-3, (cols_all[worst[0]], spec.parameters[worst[1]][0], jac[worst], fd[worst])
    # the relaxed grouser count carries a gradient into the soil forces (and only there)
    k = [p[0] for p in spec.parameters].index("grousers")
    assert abs(jac[cols_all.index("drawbar_pull.drawbar_pull_N"), k]) > 0.0
    assert jac[cols_all.index("mass_kg"), k] == 0.0


KNOWN = """scenarios = ["step_quasistatic", "tipover"]
[parameters]
"body_com.x" = [-0.3, 0.3]
[optimize]
objective = "step_quasistatic.mu_needed:min"
constraints = ["tipover.tipover_longitudinal_deg >= 40"]
starts = 3
steps = 250
learning_rate = 0.05
schedule = "cosine"
keep = 3
"""


def test_optimiser_finds_a_known_constrained_optimum(tmp_path):
    """Moving the body's centre of mass rearwards lowers the friction a step climb needs but tips the rover
    backwards sooner: the optimum lies where the longitudinal tip-over angle reaches its bound. Located
    independently (C MuJoCo kinematics of per-variant configs, brentq), the optimiser finds it to 1e-3 m."""
    with jax.numpy_rank_promotion("raise"):
        _check_known(tmp_path)


def _check_known(tmp_path):
    spec = load_sweep(_sweep_file(tmp_path, KNOWN, "known"))
    base = load_chassis("rb_val")
    space = VariantSpace(base, ("body_com.x",))
    lon = lambda x: mobility.tipover_angles(space.config([x]))["tipover_longitudinal_deg"] - 40.0  # noqa: E731
    x_ref = scipy_optimize.brentq(lon, -0.3, -0.05, xtol=1e-12)
    assert mobility.step_climb_mu_needed(space.config([x_ref - 0.01]), 0.2) < \
        mobility.step_climb_mu_needed(space.config([x_ref + 0.01]), 0.2)  # the objective pushes into the bound
    s = opt.run_optimize(spec, tmp_path / "out")
    best = s["best"][0]
    assert best["feasible"] or best["margins"]["tipover.tipover_longitudinal_deg >= 40"] > -1e-4
    assert abs(best["params"]["body_com.x"] - x_ref) < 1e-3, (best["params"], x_ref)


def test_batched_starts_give_the_answers_of_one_start_at_a_time(tmp_path):
    """Three starts optimised in one batch end where each ends when optimised alone (float64)."""
    body = KNOWN.replace("steps = 250", "steps = 30")
    spec3 = load_sweep(_sweep_file(tmp_path, body.replace("keep = 3", "keep = 6"), "b3"))  # every start's designs
    spec1 = load_sweep(_sweep_file(tmp_path, body.replace("starts = 3", "starts = 1").replace("keep = 3", "keep = 1"),
                                   "b1"))
    u0 = np.array([[0.1], [0.5], [0.9]])
    s3 = opt.run_optimize(spec3, tmp_path / "o3", initial=u0)
    assert len({round(d["params"]["body_com.x"], 6) for d in s3["best"]}) >= 3
    for i in range(3):
        s1 = opt.run_optimize(spec1, tmp_path / f"o1_{i}", initial=u0[i:i + 1])
        d1 = s1["best"][0]
        d3 = min(s3["best"], key=lambda d: abs(d["params"]["body_com.x"] - d1["params"]["body_com.x"]))
        assert abs(d3["params"]["body_com.x"] - d1["params"]["body_com.x"]) < 1e-9
        assert abs(d3["objective"] - d1["objective"]) < 1e-9
    h3 = np.asarray(s3["history"]["j"])
    assert h3.shape == (30, 3)


CLI_BODY = """soils = ["lete_sand"]
scenarios = ["drawbar_pull", "step_quasistatic", "tipover"]
[parameters]
wheel_radius = [0.10, 0.15]
body_mass = [30.0, 50.0]
grousers = [0, 12]
[scenario.drawbar_pull]
slip = 0.2
duration_s = 0.2
[scenario.step_climb]
heights = 2
resolution_over_diameter = 0.0
duration_s = 0.5
[optimize]
objective = "drawbar_pull.drawbar_pull_over_weight:max"
constraints = ["step_quasistatic.mu_needed <= 0.6", "mass_kg <= 60"]
checks = ["step_climb"]
starts = 2
steps = 3
learning_rate = 0.1
keep = 2
"""


@pytest.mark.slow
def test_optimize_cli_resumes_writes_designs_and_report(tmp_path):
    """`rcast optimize`: a run stopped after one step and resumed equals an uninterrupted one; the designs'
    chassis TOML read back to the reported parameters; every scenario is re-run as a check (the dynamic
    step climb included); the report embeds its figures; the cost is counted."""
    f = _sweep_file(tmp_path, CLI_BODY, "cli")
    spec = load_sweep(f)
    part = opt.run_optimize(spec, tmp_path / "resumed", max_steps=1)
    assert part == {"complete": False, "step": 1}
    resumed = opt.run_optimize(spec, tmp_path / "resumed")
    assert rcast(["optimize", str(f), "--out", str(tmp_path / "whole")]) == 0
    whole = json.loads((tmp_path / "whole" / "optimize.json").read_text())
    np.testing.assert_allclose(np.asarray(resumed["history"]["j"]), np.asarray(whole["history"]["j"]), rtol=1e-12)
    assert [d["params"] for d in resumed["best"]] == [d["params"] for d in whole["best"]]
    for d in whole["best"]:
        cfg = chassis_from_dict(tomllib.loads((tmp_path / "whole" / d["toml"]).read_text()))
        assert cfg.wheel_radius == pytest.approx(d["params"]["wheel_radius"], abs=1e-12)
        assert cfg.body_mass == pytest.approx(d["params"]["body_mass"], abs=1e-12)
        assert cfg.grousers == d["params"]["grousers"] == round(d["params"]["grousers"])
    assert len(whole["checks"]["step_climb"]["max_step_m"]) == len(whole["best"])
    c = whole["cost"]
    assert c["gradient_rows"] == 2 * 3 and c["gradient_cost_ratio"] > 0
    assert c["env_steps"] == pytest.approx(c["forward_env_steps_per_design"] * (c["forward_rows"] + c["gradient_cost_ratio"]
                                                                                * c["gradient_rows"]))
    assert set(whole["gradient_trust"]) == {"drawbar_pull.drawbar_pull_over_weight", "step_quasistatic.mu_needed",
                                            "mass_kg"}
    html = (tmp_path / "whole" / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 2 and "rcast optimize" in html


def test_optimize_table_errors_name_the_file_and_key(tmp_path):
    bad = CLI_BODY.replace('objective = "drawbar_pull.drawbar_pull_over_weight:max"',
                           'objective = "step_climb.max_step_m:max"').replace('"tipover"]', '"tipover", "step_climb"]')
    with pytest.raises(ConfigError, match="optimize.objective.*not differentiable"):
        load_sweep(_sweep_file(tmp_path, bad, "bad1"))
    bad = CLI_BODY.replace('"mass_kg <= 60"', '"mass_kg < 60"')
    with pytest.raises(ConfigError, match="optimize.constraints"):
        load_sweep(_sweep_file(tmp_path, bad, "bad2"))
    bad = CLI_BODY.replace('checks = ["step_climb"]', 'checks = ["nope"]')
    with pytest.raises(ConfigError, match="optimize.checks"):
        load_sweep(_sweep_file(tmp_path, bad, "bad5"))
    bad = CLI_BODY.replace("steps = 3", "steps = 3\nscreen = 1")
    with pytest.raises(ConfigError, match="optimize.screen"):
        load_sweep(_sweep_file(tmp_path, bad, "bad3"))
    spec = load_sweep(_sweep_file(tmp_path, CLI_BODY.replace('"mass_kg <= 60"', '"drawbar_pull.nope <= 1"'), "bad4"))
    with pytest.raises(ConfigError, match="optimize.constraints.*drawbar_pull_over_weight"):
        opt.run_optimize(spec, tmp_path / "bad4")
    assert rcast(["optimize", str(_sweep_file(tmp_path, "scenarios = [\"tipover\"]\n[parameters]\nbody_mass = [30.0, 50.0]\n",
                                              "noopt")), "--out", str(tmp_path / "n")]) == 2
