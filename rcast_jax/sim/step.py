"""One simulation step: MJX multibody dynamics + JAX wheel-ground forces on the current state.

``mjx.step`` would integrate from forces computed on the previous state (a one-step lag). The step is
split instead (MJX notes): ``fwd_position`` and ``fwd_velocity`` on the current state, then the
wheel-ground wrench of every wheel (vmapped force law) is written to ``xfrc_applied``, the differential
coupling torque to ``qfrc_applied``, the motor torques to ``ctrl``; then ``fwd_actuation``,
``fwd_acceleration`` and the semi-implicit Euler integrator. No MuJoCo contact or constraint is active,
so the constraint solver never runs.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
from rcast_jax.core.mjx_import import make_data, mjx

from rcast_jax.chassis.model import Rover
from rcast_jax.contact.base import WheelForce, WheelState
from rcast_jax.core.pytree import pytree_dataclass
from rcast_jax.core.smath import cross


@pytree_dataclass
class StepOutput:
    """Per-step diagnostics: ``wheel`` is a :class:`WheelForce` batched over wheels (W,)."""

    wheel: WheelForce


def initial_data(rover: Rover, qpos, qvel=None) -> mjx.Data:
    """mjx.Data at ``qpos`` (and ``qvel``), kinematics not yet computed."""
    d = make_data(rover.mx)
    d = d.replace(qpos=jnp.asarray(qpos, dtype=d.qpos.dtype))
    if qvel is not None:
        d = d.replace(qvel=jnp.asarray(qvel, dtype=d.qvel.dtype))
    return d


def wheel_states(rover: Rover, d: mjx.Data) -> WheelState:
    """World-frame state of every wheel (needs ``fwd_position`` and ``fwd_velocity`` done on ``d``)."""
    lay = rover.layout
    wb = jnp.asarray(lay.wheel_body)
    center = d.xpos[wb]
    axle = d.xmat[wb][:, :, 1]
    cvel = d.cvel[wb]
    omega, v_ref = cvel[:, :3], cvel[:, 3:]
    ref = d.subtree_com[jnp.asarray(rover.mx.body_rootid)[wb]]
    vel = v_ref + cross(omega, center - ref)
    return WheelState(center=center, axle=axle, vel=vel, omega=omega, radius=rover.wheel_radius,
                      width=rover.wheel_width)


def differential_qfrc(rover: Rover, d: mjx.Data) -> jnp.ndarray:
    """Generalised forces of the stiff differential: tau_a = tau_b = -k (q_a + q_b) - c (v_a + v_b).

    Equal torques on both rocker joints are the constraint force of q_a + q_b = 0 (body pitch = mean
    rocker pitch); the reaction on the body follows from the hinge joints.
    """
    qfrc = jnp.zeros(rover.layout.nv, dtype=d.qvel.dtype)
    for (a, b), (qa_adr, qb_adr) in zip(rover.layout.diff_dofs, rover.layout.diff_qpos):
        qa, qb = d.qpos[qa_adr], d.qpos[qb_adr]
        tau = -rover.diff_stiffness * (qa + qb) - rover.diff_damping * (d.qvel[a] + d.qvel[b])
        qfrc = qfrc.at[a].add(tau).at[b].add(tau)
    return qfrc


def wheel_pd_torque(rover: Rover, d: mjx.Data, target_angle, target_rate, kp, kd) -> jnp.ndarray:
    """Motor torques (W,) of PD servos on the wheel spin joints [N m]."""
    lay = rover.layout
    q = d.qpos[jnp.asarray(lay.wheel_qpos)]
    v = d.qvel[jnp.asarray(lay.wheel_dof)]
    return kp * (target_angle - q) + kd * (target_rate - v)


def step(rover: Rover, d: mjx.Data, terrain, ground, ctrl, qfrc_extra=None) -> tuple[mjx.Data, StepOutput]:
    """Advance one step with wheel-ground forces from ``ground.wheel_force(terrain, wheel)``.

    Args:
      rover: the compiled rover (variant fields may be batched outside with vmap).
      d: current mjx.Data.
      terrain: a terrain (``rcast_jax.terrain``).
      ground: a wheel-ground model (``rcast_jax.contact``), shared by all wheels.
      ctrl: (nu,) actuator controls (motor torques [N m]).
      qfrc_extra: optional (nv,) extra generalised forces.
    """
    m = rover.mx
    d = mjx.fwd_position(m, d)
    d = mjx.fwd_velocity(m, d)
    ws = wheel_states(rover, d)
    wf = jax.vmap(ground.wheel_force, in_axes=(None, 0))(terrain, ws)
    xfrc = jnp.zeros((rover.layout.nbody, 6), dtype=d.qpos.dtype)
    xfrc = xfrc.at[jnp.asarray(rover.layout.wheel_body)].set(jnp.concatenate([wf.force, wf.torque], axis=-1))
    qfrc = differential_qfrc(rover, d)
    if qfrc_extra is not None:
        qfrc = qfrc + qfrc_extra
    d = d.replace(xfrc_applied=xfrc, qfrc_applied=qfrc, ctrl=jnp.asarray(ctrl, dtype=d.qpos.dtype))
    d = mjx.fwd_actuation(m, d)
    d = mjx.fwd_acceleration(m, d)
    d = d.replace(qacc=d.qacc_smooth)
    d = mjx.euler(m, d)
    return d, StepOutput(wheel=wf)


def chassis_pose(rover: Rover, d: mjx.Data):
    """(position (3,), rotation matrix (3, 3)) of the chassis body from qpos (free joint)."""
    pos = d.qpos[:3]
    w, x, y, z = d.qpos[3], d.qpos[4], d.qpos[5], d.qpos[6]
    rot = jnp.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    return pos, rot
