"""Soft-soil wheel-ground model: the terramechanics force function driven by the wheel's 3-D state.

Per wheel: the deepest terrain contact gives the sinkage h (rim depth below the undisturbed surface)
and the surface normal n; the wheel frame is lateral a = axle projected off n, forward e = a x n. With
v_x = v.e, v_y = v.a, omega = w.axle and beta = atan2(v_y, |v_x|), the force function returns drawbar
pull, vertical force, resisting torque and lateral force, applied as

    F = DP e + (Fz - c_v v.n) n + Fy a,      M = -T axle + (-(r - h) n) x (Fy a)

c_v [N s/m] is a viscous sinkage-rate damping, the lumped form of SCM's pressure damping term
(Chrono ``SCMTerrain``: sigma += -V_n R): soil dissipates energy when a wheel sinks or bounces; it
vanishes in steady state. The lateral force acts at the contact patch, r - h below the axle.
"""
from __future__ import annotations

import jax.numpy as jnp

from rcast_jax.contact.base import WheelForce, WheelState
from rcast_jax.core.pytree import pytree_dataclass, static_field
from rcast_jax.core.smath import cross, safe_norm
from rcast_jax.terramechanics.forces import ModelSpec, wheel_soil_forces
from rcast_jax.terramechanics.params import Soil, Wheel


@pytree_dataclass
class SoilContact:
    """Attributes: soil, wheel (tread geometry; radius/width come from the WheelState), damping c_v
    [N s/m], spec (static effects and quadrature order)."""

    soil: Soil
    wheel: Wheel
    damping: jnp.ndarray = 200.0
    spec: ModelSpec = static_field(default=ModelSpec())

    def wheel_force(self, terrain, ws: WheelState) -> WheelForce:
        c = terrain.wheel_contacts(ws.center, ws.axle, ws.radius)
        k = jnp.argmax(c.depth)
        h = c.depth[k]
        n = c.normal[k]
        touching = c.active[k] > 0.0
        lat = ws.axle - jnp.sum(ws.axle * n) * n
        lat = lat / jnp.maximum(safe_norm(lat), 1e-9)  # guard: axle along the normal (wheel on its side)
        fwd = cross(lat, n)
        vx = jnp.sum(ws.vel * fwd)
        vy = jnp.sum(ws.vel * lat)
        omega = jnp.sum(ws.omega * ws.axle)
        beta = jnp.arctan2(vy, jnp.maximum(jnp.abs(vx), 1e-6))  # guard: pure side slip -> beta = +-90 deg
        wheel = self.wheel.replace(radius=ws.radius, width=ws.width)
        f = wheel_soil_forces(self.soil, wheel, h, vx, omega, beta, self.spec)
        vn = jnp.sum(ws.vel * n)
        fz = f.vertical_force - jnp.where(touching, self.damping * vn, 0.0)
        force = f.drawbar_pull * fwd + fz * n + f.lateral_force * lat
        roll = cross(-(ws.radius - h) * n, f.lateral_force * lat)
        torque = -f.torque * ws.axle + roll
        return WheelForce(force=force, torque=torque, normal=fz, tangential=jnp.abs(f.drawbar_pull), depth=h,
                          slip=f.slip)
