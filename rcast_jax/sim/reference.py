"""C MuJoCo reference stepping with externally computed wheel-ground forces.

Same split as :func:`rcast_jax.sim.step.step`: ``mj_step1`` (position and velocity stages on the
current state), then the forces, then ``mj_step2`` (actuation, acceleration, Euler integration).
``force_fn(m, d) -> (xfrc_applied (nbody, 6), qfrc_applied (nv,), ctrl (nu,))`` may compute them any
way (our JAX force law on ``mjx.put_data``, or numpy), so MJX and C MuJoCo can be compared on exactly
the same applied forces, and C MuJoCo serves as the CPU baseline.
"""
from __future__ import annotations

from typing import Callable

import mujoco
import numpy as np


def c_rollout(m: mujoco.MjModel, qpos0, n_steps: int, force_fn: Callable, qvel0=None, record=None):
    """Step ``m`` from ``qpos0`` for ``n_steps``; returns (final MjData, list of recorded values)."""
    d = mujoco.MjData(m)
    d.qpos[:] = qpos0
    if qvel0 is not None:
        d.qvel[:] = qvel0
    out = []
    for _ in range(n_steps):
        mujoco.mj_step1(m, d)
        xfrc, qfrc, ctrl = force_fn(m, d)
        d.xfrc_applied[:] = xfrc
        d.qfrc_applied[:] = qfrc
        d.ctrl[:] = ctrl
        mujoco.mj_step2(m, d)
        if record is not None:
            out.append(record(d))
    return d, out


def jax_force_fn(rover, terrain, ground, ctrl_fn):
    """A ``force_fn`` that evaluates our JAX wheel-ground law on the C state (via ``mjx.put_data``)."""
    import jax
    import jax.numpy as jnp
    from rcast_jax.core.mjx_import import mjx

    from rcast_jax.sim.step import differential_qfrc, wheel_states

    @jax.jit
    def forces(dx):
        ws = wheel_states(rover, dx)
        wf = jax.vmap(ground.wheel_force, in_axes=(None, 0))(terrain, ws)
        xfrc = jnp.zeros((rover.layout.nbody, 6), dtype=dx.qpos.dtype)
        xfrc = xfrc.at[jnp.asarray(rover.layout.wheel_body)].set(jnp.concatenate([wf.force, wf.torque], axis=-1))
        return xfrc, differential_qfrc(rover, dx), ctrl_fn(rover, dx)

    def fn(m, d):
        dx = mjx.put_data(m, d)
        xfrc, qfrc, ctrl = forces(dx)
        return np.asarray(xfrc), np.asarray(qfrc), np.asarray(ctrl)

    return fn
