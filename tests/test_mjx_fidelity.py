"""MJX against C MuJoCo, JAX model fields against MuJoCo's compiler, gradients against finite differences."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rcast_jax import terrain as T
from rcast_jax.chassis import build_rover, mj_model, with_params
from rcast_jax.chassis.rocker_bogie import flat_qpos
from rcast_jax.contact import Coulomb, RigidPenalty
from rcast_jax.sim import initial_data, step, wheel_pd_torque
from rcast_jax.sim.reference import c_rollout, jax_force_fn

RANK_PROMOTION = "allow"  # MJX internals broadcast implicitly
DT = 2e-4
# MJX and C MuJoCo run the same float64 arithmetic in a different order; over 1000 stiff-contact steps
# the states agree to ~1e-9 (measured); 1e-7 leaves room for platform differences.
STATE_TOL = 1e-7


def _ground():
    return RigidPenalty(stiffness=jnp.asarray(2e5), damping=jnp.asarray(1e3),
                        tangential=Coulomb(mu=jnp.asarray(0.7), v_smooth=jnp.asarray(0.05)))


def _ctrl(rover, d):
    # drive all wheels towards 2 rad/s (a real scenario: rolling over a step edge)
    return wheel_pd_torque(rover, d, 0.0, 2.0, 0.0, 3.0)


def test_mjx_rollout_matches_c_mujoco(rb_val):
    rover, m = build_rover(rb_val, timestep=DT)
    terr = T.step(0.08, edge_x=0.0, upper="+x")
    ground = _ground()
    # front wheels just behind a step up, dropped from 1 mm above the ground
    q0 = flat_qpos(rb_val, rover.layout, ground_z=0.0, rear_x=-0.95, depth=-0.001)
    n = 1000

    def body(d, _):
        d, _ = step(rover, d, terr, ground, _ctrl(rover, d))
        return d, None

    d_mjx, _ = jax.jit(lambda d: jax.lax.scan(body, d, None, length=n))(initial_data(rover, q0))
    d_c, _ = c_rollout(m, q0, n, jax_force_fn(rover, terr, ground, _ctrl))
    moved = np.abs(np.asarray(d_mjx.qpos) - q0).max()
    assert moved > 1e-3  # the rover really moved (wheels spun, suspension settled)
    np.testing.assert_allclose(np.asarray(d_mjx.qpos), d_c.qpos, atol=STATE_TOL)
    np.testing.assert_allclose(np.asarray(d_mjx.qvel), d_c.qvel, atol=STATE_TOL * 100)  # velocities ~100x qpos/s


def test_jax_model_fields_match_mujoco_compiler(rb_val):
    """Fields rebuilt in JAX from parameters equal C MuJoCo's compiled fields, for a modified variant too."""
    variant = rb_val.replace(body_mass=33.0, wheel_radius=0.11, bogie_pivot=(0.25, -0.12), rocker_com=(-0.1, -0.1),
                             middle_wheel=(-0.24, -0.17), wheel_mass=1.2, track=0.9)
    rover, _ = build_rover(rb_val, timestep=DT)
    for cfg in (rb_val, variant):
        m = mj_model(cfg, DT)
        r = with_params(rover, cfg, cfg.params())
        for name in ("body_pos", "body_mass", "body_ipos", "body_inertia", "body_subtreemass"):
            np.testing.assert_allclose(np.asarray(getattr(r.mx, name)), getattr(m, name), rtol=1e-12, atol=1e-12,
                                       err_msg=name)
        np.testing.assert_array_equal(m.body_iquat, np.tile([1.0, 0, 0, 0], (m.nbody, 1)))
        assert float(r.wheel_radius[0]) == cfg.wheel_radius


def _rollout_final_x(rover, cfg, params, n=300):
    r = with_params(rover, cfg, params)
    q0 = flat_qpos(cfg, rover.layout, ground_z=0.0, rear_x=0.0, depth=0.0005)
    terr = T.flat(0.0)
    ground = _ground()

    def body(d, _):
        tau = jnp.full(6, 1.5)  # constant drive torque [N m]
        d, _ = step(r, d, terr, ground, tau)
        return d, None

    d, _ = jax.lax.scan(body, initial_data(r, q0), None, length=n)
    return d.qpos[0] + 0.3 * d.qpos[2]


def test_rollout_gradient_matches_central_differences(rb_val):
    """d(final x + 0.3 final z)/d(body mass, wheel radius, bogie pivot) through a 300-step rollout."""
    rover, _ = build_rover(rb_val, timestep=DT)
    p0 = rb_val.params()
    f = jax.jit(lambda p: _rollout_final_x(rover, rb_val, p))
    grad = jax.jit(jax.grad(lambda p: _rollout_final_x(rover, rb_val, p)))(p0)
    for field, scale in (("body_mass", 1.0), ("wheel_radius", 0.01), ("bogie_pivot", 0.01)):
        direction = jnp.ones_like(getattr(p0, field))
        g = float(jnp.sum(getattr(grad, field) * direction))
        h = 1e-6 * scale
        plus = p0.replace(**{field: getattr(p0, field) + h * direction})
        minus = p0.replace(**{field: getattr(p0, field) - h * direction})
        fd = float((f(plus) - f(minus)) / (2 * h))
        assert np.isfinite(g) and abs(g) > 0, field
        # float64 central differences with h ~1e-6 relative: truncation + rounding ~1e-6 of the derivative
        assert g == pytest.approx(fd, rel=1e-4, abs=1e-9), field
