"""Array-built variants (the sweep path) equal the per-variant path (config objects), float64 on the CPU:
validity codes against ``validate``'s ConfigError, model fields against C MuJoCo compiling each variant's own
MJCF, environments (parameters, ground, terrain, gravity, initial state) and short rollouts against the
per-variant batch functions, tip-over against C MuJoCo's kinematics (issue 12, item 2)."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rcast_jax.chassis import families, load_chassis, mj_model
from rcast_jax.chassis.variants import VariantSpace
from rcast_jax.core.errors import ConfigError
from rcast_jax.design.sweepfile import load_sweep
from rcast_jax.scenarios import arrays, mobility
from rcast_jax import terrain as terrain_lib
from rcast_jax.scenarios.rover_runs import Env, gravity_vector, initial_pose, make_kernel, stack_envs
from rcast_jax.terramechanics import load_soil

RANK_PROMOTION = "allow"  # MJX internals broadcast implicitly
N = 64
# a three-bogie space wide enough that some variants are impossible (legs shorter than the wheel radius,
# wheels overlapping)
THREE_BOGIE = (("wheel_radius", 0.10, 0.16), ("wheel_width", 0.06, 0.14), ("side_pivot.x", 0.10, 0.30),
               ("front_leg.x", 0.15, 0.35), ("middle_leg.x", -0.30, -0.12), ("rear_pivot.x", -0.60, -0.40),
               ("rear_leg.z", -0.08, -0.02), ("leg_length", 0.12, 0.28), ("body_mass", 30.0, 50.0),
               ("grousers", 0, 18), ("grouser_height", 0.0, 0.01))


# rb_example's space widened until every rocker-bogie check fails somewhere
RB_WIDE = (("wheel_radius", 0.05, 0.35), ("wheel_width", 0.05, 0.9), ("rear_wheel.x", -0.8, 0.1),
           ("rear_wheel.z", -0.5, 0.2), ("bogie_pivot.x", -0.2, 0.4), ("bogie_pivot.z", -0.4, 0.3),
           ("middle_wheel.x", -0.4, 0.3), ("middle_wheel.z", -0.3, 0.2), ("front_wheel.x", -0.2, 0.4),
           ("front_wheel.z", -0.3, 0.2), ("grouser_height", 0.0, 0.1))
THREE_WIDE = (("wheel_radius", 0.08, 0.3), ("wheel_width", 0.06, 0.9), ("side_pivot.x", -0.1, 0.40),
              ("front_leg.x", -0.1, 0.45), ("middle_leg.x", -0.40, 0.1), ("rear_pivot.x", -0.70, 0.1),
              ("rear_leg.z", -0.4, 0.3), ("leg_length", 0.10, 0.35), ("grouser_height", 0.0, 0.1))


def _space(kind):
    rng = np.random.default_rng(7)
    if kind == "rb_example":
        spec = load_sweep("sweeps/rb_example.toml")
        base, names = load_chassis(spec.chassis), tuple(p[0] for p in spec.parameters)
        lo, hi = np.array([p[1] for p in spec.parameters]), np.array([p[2] for p in spec.parameters])
    elif kind in ("rb_wide", "three_wide"):
        table = RB_WIDE if kind == "rb_wide" else THREE_WIDE
        base = load_chassis("rb_val" if kind == "rb_wide" else "three_bogie")
        names = tuple(n for n, _, _ in table)
        lo, hi = np.array([p[1] for p in table]), np.array([p[2] for p in table])
        rows = lo + (hi - lo) * rng.random((2048, len(names)))
        if kind == "rb_wide":  # coinciding bogie wheels (measure zero for random rows)
            r = np.array([0.1, 0.1, -0.5, -0.3, 0.2, -0.15, 0.25, -0.15, 0.25, -0.15, 0.0])
            rows = np.concatenate([rows, r[None]])
        return VariantSpace(base, names), rows
    else:
        base = load_chassis("three_bogie")
        names = tuple(n for n, _, _ in THREE_BOGIE)
        lo, hi = np.array([p[1] for p in THREE_BOGIE]), np.array([p[2] for p in THREE_BOGIE])
    rows = lo + (hi - lo) * rng.random((N, len(names)))
    return VariantSpace(base, names), rows


def _per_variant(space, rows):
    cfgs, keys = [], []
    for r in rows:
        try:
            cfgs.append(space.config(r))
            keys.append(None)
        except ConfigError as exc:
            cfgs.append(None)
            keys.append(exc.key)
    return cfgs, keys


@pytest.fixture(scope="module", params=["rb_example", "three_bogie"])
def case(request):
    space, rows = _space(request.param)
    cfgs, keys = _per_variant(space, rows)
    return space, rows, cfgs, keys


def test_validity_codes_match_validate(case):
    """Each row's code names the check that ``validate`` raises first (0 where it raises nothing)."""
    space, rows, cfgs, keys = case
    codes = np.asarray(jax.jit(jax.vmap(space.reason_code))(jnp.asarray(rows)))
    reasons = families.family(space.base.family).reasons
    for i, (code, key) in enumerate(zip(codes, keys)):
        if key is None:
            assert code == 0, (i, code, reasons[code - 1])
        else:
            assert code > 0 and reasons[code - 1][0] == key, (i, code, key)


@pytest.mark.parametrize("kind", ["rb_wide", "three_wide"])
def test_every_check_is_exercised(kind):
    """Wide spaces hit valid rows and every validity check (codes equal validate's first failure)."""
    space, rows = _space(kind)
    codes = np.asarray(jax.jit(jax.vmap(space.reason_code))(jnp.asarray(rows)))
    _, keys = _per_variant(space, rows)
    reasons = families.family(space.base.family).reasons
    for code, key in zip(codes, keys):
        assert (code == 0) == (key is None) and (key is None or reasons[code - 1][0] == key), (code, key)
    assert set(codes.tolist()) == set(range(len(reasons) + 1)), np.bincount(codes)


def test_model_fields_match_c_mujoco(case):
    """with_params on the array-built parameters gives the fields C MuJoCo compiles from each variant's MJCF."""
    from rcast_jax.chassis import build_rover, with_params
    space, rows, cfgs, _ = case
    rover0, _ = build_rover(space.base)
    ok = [i for i, c in enumerate(cfgs) if c is not None]
    vs = arrays.build_variants(space, jnp.asarray(rows[ok]))
    mx = jax.vmap(lambda p: with_params(rover0, space.base, p).mx)(vs.params)
    for j, i in enumerate(ok):
        m = mj_model(cfgs[i])
        for f in ("body_pos", "body_mass", "body_ipos", "body_inertia", "body_subtreemass"):
            np.testing.assert_allclose(np.asarray(getattr(mx, f))[j], getattr(m, f), rtol=0, atol=1e-12, err_msg=f)


def test_envs_and_rollouts_equal_the_per_variant_path(case):
    space, rows, cfgs, _ = case
    ok = [i for i, c in enumerate(cfgs) if c is not None]
    soils = [load_soil("dry_sand"), load_soil("lunar_soil")]
    p = {"rim_speed_m_s": 0.2, "duration_s": 0.2}
    plan = arrays.Plan.make(space, "flat_drive", p)
    envs = arrays.build_envs(plan, jnp.asarray(rows[ok]), arrays.soil_table(soils))
    settings = plan.settings
    # the per-variant path's environments, built as mobility.batch_flat_drive builds them
    _, r0, _ = make_kernel(space.base, settings)
    ref = stack_envs([Env(params=cfgs[i].params(), ground=mobility._soil_ground(cfgs[i], s),
                          terrain=terrain_lib.flat(0.0), gravity=jnp.asarray(gravity_vector(cfgs[i].gravity)),
                          slip=jnp.asarray(0.0), q0=jnp.asarray(initial_pose(cfgs[i], r0.layout, 0.0, 0.0)))
                      for i in ok for s in soils])
    flat = jax.tree_util.tree_map(lambda x: x[:, :, 0].reshape((-1,) + x.shape[3:]), envs)
    assert jax.tree_util.tree_structure(flat) == jax.tree_util.tree_structure(ref)
    for a, b in zip(jax.tree_util.tree_leaves(flat), jax.tree_util.tree_leaves(ref)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-12, atol=1e-12)
    # short rollouts: the sweep's stage against the per-variant batch function
    got = jax.device_get(arrays.stage(plan, jnp.asarray(rows[ok]), arrays.soil_table(soils)))
    want = mobility.batch_flat_drive([cfgs[i] for i in ok], soils, settings=settings, base=space.base)[0]
    for k in ("speed_m_s", "slip", "sinkage_m", "power_W", "cost_of_transport"):
        np.testing.assert_allclose(got[k], want[k], rtol=1e-12, atol=1e-12, err_msg=k)
    assert np.all(got["flag"] == want["flag"])


def test_step_climb_grid_and_tipover_equal_the_per_variant_path(case):
    """Step climb on its grid alone (no bisection) and the tip-over angles, against mobility (C MuJoCo
    kinematics for the tip-over)."""
    space, rows, cfgs, _ = case
    ok = [i for i, c in enumerate(cfgs) if c is not None][:8]
    p = {"mu": 0.7, "max_height_over_diameter": 0.5, "heights": 2, "rim_speed_m_s": 0.3, "duration_s": 0.3,
         "resolution_over_diameter": 0.0}
    plan = arrays.Plan.make(space, "step_climb", p)
    got = jax.device_get(arrays.stage(plan, jnp.asarray(rows[ok])))
    want = mobility.batch_step_climb([cfgs[i] for i in ok], mu=0.7, settings=plan.settings,
                                     fractions=np.linspace(0.25, 0.5, 2), base=space.base)[0]
    for k in ("max_step_m", "max_step_over_diameter"):
        np.testing.assert_allclose(got[k], want[k], rtol=1e-12, atol=1e-12, err_msg=k)
    # the step terrain of each variant: face at the wheelbase + r + margin, as the per-variant path puts it
    heights = jnp.full(len(ok), 0.1)
    envs = arrays.build_envs(plan, jnp.asarray(rows[ok]), heights=heights)
    for j, i in enumerate(ok):
        edge = mobility._front_minus_rear(cfgs[i]) + cfgs[i].wheel_radius + 0.05
        np.testing.assert_allclose(np.asarray(envs.terrain.vertices[j]),
                                   [[-200.0, 0.0], [edge, 0.0], [edge, 0.1], [200.0, 0.1]], rtol=0, atol=1e-12)
    tip = jax.device_get(arrays.stage(arrays.Plan.make(space, "tipover", {}), jnp.asarray(rows[ok])))
    for j, i in enumerate(ok):
        ref = mobility.tipover_angles(cfgs[i])
        for k, v in ref.items():
            assert tip[k][j] == pytest.approx(v, rel=1e-12, abs=1e-12), k


def test_invalid_rows_never_poison_their_batch():
    """An impossible geometry in the batch is flagged (code, flag -1, NaN metrics); its neighbours give the
    numbers they give alone."""
    space, rows = _space("rb_wide")
    codes = np.asarray(jax.vmap(space.reason_code)(jnp.asarray(rows)))
    bad, good = int(np.flatnonzero(codes > 0)[0]), np.flatnonzero(codes == 0)[:2]
    plan = arrays.Plan.make(space, "flat_drive", {"rim_speed_m_s": 0.2, "duration_s": 0.1})
    soils = arrays.soil_table([load_soil("dry_sand")])
    mixed = jax.device_get(arrays.stage(plan, jnp.asarray(rows[[good[0], bad, good[1]]]), soils))
    alone = jax.device_get(arrays.stage(plan, jnp.asarray(rows[[good[0], good[0], good[1]]]), soils))
    assert mixed["code"][1] > 0 and mixed["flag"][1, 0] == -1 and np.isnan(mixed["speed_m_s"][1, 0])
    np.testing.assert_array_equal(mixed["speed_m_s"][[0, 2]], alone["speed_m_s"][[0, 2]])
    assert np.all(np.isfinite(mixed["speed_m_s"][[0, 2]]))
