"""Joint servos: wheel motors plus position hold of the actuated walking and steering joints."""
from __future__ import annotations

import jax.numpy as jnp

from rcast_jax.chassis.model import Rover
from rcast_jax.chassis.spec import HOLD_KD, HOLD_KP


def hold_gains(cfg) -> tuple[float, float]:
    """(kp, kd) of the hold servo of ``cfg`` (its own, or the defaults for families without actuated joints)."""
    return float(getattr(cfg, "servo_kp", HOLD_KP)), float(getattr(cfg, "servo_kd", HOLD_KD))


def actuator_controls(rover: Rover, d, wheel_torque, hold_qpos, kp: float = HOLD_KP, kd: float = HOLD_KD):
    """ctrl (nu,): wheel torques on the spin motors; PD position servos (kp [N m/rad], kd [N m s/rad])
    holding every walking and steering joint at ``hold_qpos`` (the qpos of the set points)."""
    lay = rover.layout
    ctrl = jnp.zeros(lay.nu, dtype=d.qpos.dtype).at[jnp.asarray(lay.wheel_actuator)].set(wheel_torque)
    for dofs, qadr, acts in ((lay.walk_dofs, lay.walk_qpos, lay.walk_actuator),
                             (lay.steer_dofs, lay.steer_qpos, lay.steer_actuator)):
        if not acts:
            continue
        q = d.qpos[jnp.asarray(qadr)]
        v = d.qvel[jnp.asarray(dofs)]
        target = jnp.asarray(hold_qpos)[jnp.asarray(qadr)]
        ctrl = ctrl.at[jnp.asarray(acts)].set(kp * (target - q) - kd * v)
    return ctrl
