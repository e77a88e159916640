"""Rigid wheel-ground contact: penalty normal force plus a pluggable tangential law.

Normal force (RCAST paper, section 3: "a penalty force ... depends on both the position and velocity
of each wheel in contact"), per contact candidate k with depth delta_k and depth rate:

    N_k = max(k_p delta_k + c_p d(delta_k)/dt, 0)        (only while delta_k > 0)

The disc's rim point moves with the centre along the normal (omega x (p - c) is perpendicular to
the radius), so d(delta)/dt = -v_c . n_k.

Tangential laws (each a frozen PyTree holding its own parameters):

* :class:`Coulomb`: F_t = -mu N v_t / sqrt(|v_t|^2 + v_s^2), v_t the slip velocity of the contact
  point in the tangent plane, regularised at zero speed by v_s.
* :class:`FixedDirection`: F_t = mu N t with t = axle x n, the in-plane contact tangent, its sign
  chosen so that the wheel's forward axis (axle x z) points towards a fixed world direction. This is the law of the paper's step-descent validation
  ("F = mu N" on every wheel, mu set by a controller), independent of velocity. Out of the wheel
  plane (along the axle) a regularised Coulomb force with ``lateral_mu`` resists side slip; it is zero
  in a symmetric planar equilibrium, but without it a 3-D rover has no lateral or yaw restraint at all.
"""
from __future__ import annotations

import jax.numpy as jnp

from rcast_jax.contact.base import WheelForce, WheelState
from rcast_jax.core.pytree import pytree_dataclass
from rcast_jax.core.smath import cross, safe_norm


@pytree_dataclass
class Coulomb:
    """Regularised Coulomb friction.

    Attributes:
      mu: friction coefficient [-].
      v_smooth: regularisation speed v_s [m/s] (about 0.05 m/s at dt = 1 ms, MJX notes).
    """

    mu: jnp.ndarray
    v_smooth: jnp.ndarray = 0.05

    def force(self, normal_force, normal, axle, slip_velocity):
        v_t = slip_velocity - jnp.sum(slip_velocity * normal, axis=-1, keepdims=True) * normal
        speed = jnp.sqrt(jnp.sum(v_t * v_t, axis=-1, keepdims=True) + self.v_smooth ** 2)
        return -self.mu * normal_force[..., None] * v_t / speed


@pytree_dataclass
class FixedDirection:
    """F = mu N along the contact tangent t = axle x n, oriented towards ``direction``.

    Attributes:
      mu: friction coefficient (may be negative while a controller drives the rover) [-].
      direction: (3,) world direction the tangent is oriented towards [-].
      lateral_mu: Coulomb coefficient against slip along the axle [-] (0: laterally frictionless).
      v_smooth: regularisation speed of the lateral Coulomb force [m/s].
    """

    mu: jnp.ndarray
    direction: jnp.ndarray = (1.0, 0.0, 0.0)
    lateral_mu: jnp.ndarray = 0.0
    v_smooth: jnp.ndarray = 0.01

    def force(self, normal_force, normal, axle, slip_velocity):
        axle = jnp.broadcast_to(axle, normal.shape)
        t = cross(axle, normal)
        t = t / jnp.maximum(safe_norm(t, keepdims=True), 1e-12)  # guard: n parallel to axle never occurs on a disc
        # Orient by the wheel's forward axis (axle x z_world), not by t itself: on a vertical face t is
        # perpendicular to ``direction`` and its sign would flip with rounding noise.
        z_hat = jnp.zeros_like(axle).at[..., 2].set(1.0)
        forward = cross(axle, z_hat)
        sign = jnp.where(jnp.sum(forward * jnp.asarray(self.direction), axis=-1, keepdims=True) >= 0.0, 1.0, -1.0)
        v_lat = jnp.sum(slip_velocity * axle, axis=-1, keepdims=True)
        lateral = -self.lateral_mu * normal_force[..., None] * v_lat / jnp.sqrt(v_lat ** 2 + self.v_smooth ** 2) * axle
        return self.mu * normal_force[..., None] * sign * t + lateral


@pytree_dataclass
class RigidPenalty:
    """Penalty contact of a rigid disc wheel with rigid terrain.

    Attributes:
      stiffness: penalty stiffness k_p [N/m].
      damping: penalty damping c_p [N s/m].
      tangential: the tangential law (:class:`Coulomb` or :class:`FixedDirection`).
    """

    stiffness: jnp.ndarray
    damping: jnp.ndarray
    tangential: Coulomb | FixedDirection

    def wheel_force(self, terrain, wheel: WheelState) -> WheelForce:
        c = terrain.wheel_contacts(wheel.center, wheel.axle, wheel.radius)
        rate = -jnp.sum(wheel.vel * c.normal, axis=-1)
        n_mag = jnp.maximum(self.stiffness * c.depth + self.damping * rate, 0.0) * c.active
        lever = c.point - wheel.center
        slip = wheel.vel + cross(jnp.broadcast_to(wheel.omega, lever.shape), lever)
        f_t = self.tangential.force(n_mag, c.normal, wheel.axle, slip)
        f = n_mag[:, None] * c.normal + f_t
        force = jnp.sum(f, axis=0)
        torque = jnp.sum(cross(lever, f), axis=0)
        return WheelForce(
            force=force,
            torque=torque,
            normal=jnp.sum(n_mag),
            tangential=safe_norm(jnp.sum(f_t, axis=0)),
            depth=jnp.max(c.depth),
            slip=jnp.zeros_like(n_mag[0]),
        )
