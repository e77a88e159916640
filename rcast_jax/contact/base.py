"""Wheel state and wheel force containers shared by every wheel-ground model."""
from __future__ import annotations

import jax.numpy as jnp

from rcast_jax.core.pytree import pytree_dataclass


@pytree_dataclass
class WheelState:
    """Kinematic state of one wheel, world frame.

    Attributes:
      center: (3,) wheel centre [m].
      axle: (3,) unit spin axis (positive spin = right-hand rule about it) [-].
      vel: (3,) linear velocity of the centre [m/s].
      omega: (3,) angular velocity of the wheel body [rad/s].
      radius: () rim radius [m].
      width: () wheel width [m].
    """

    center: jnp.ndarray
    axle: jnp.ndarray
    vel: jnp.ndarray
    omega: jnp.ndarray
    radius: jnp.ndarray
    width: jnp.ndarray


@pytree_dataclass
class WheelForce:
    """Resultant ground wrench on one wheel and per-wheel diagnostics.

    Attributes:
      force: (3,) total ground force on the wheel, world frame [N].
      torque: (3,) total ground torque about the wheel centre, world frame [N m].
      normal: () sum of normal force magnitudes [N].
      tangential: () magnitude of the summed tangential force [N].
      depth: () largest penetration / sinkage [m].
      slip: () longitudinal slip ratio (0 where the model does not define one) [-].
    """

    force: jnp.ndarray
    torque: jnp.ndarray
    normal: jnp.ndarray
    tangential: jnp.ndarray
    depth: jnp.ndarray
    slip: jnp.ndarray
