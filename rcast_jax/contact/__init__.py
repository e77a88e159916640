"""Layer 2: wheel-ground force models, all behind one signature.

``model.wheel_force(terrain, wheel) -> WheelForce`` for one wheel; vmap outside for many wheels,
rovers and designs. Models: :class:`RigidPenalty` (penalty normal force on penetration and its rate, as
in the RCAST paper, with a pluggable tangential law) and the soft-soil models of
:mod:`rcast_jax.contact.soil`.
"""
from rcast_jax.contact.base import WheelForce, WheelState
from rcast_jax.contact.rigid import Coulomb, FixedDirection, RigidPenalty

__all__ = ["Coulomb", "FixedDirection", "RigidPenalty", "WheelForce", "WheelState"]
