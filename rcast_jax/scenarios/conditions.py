"""The one place for the full-rover scenarios' conditions: time step, motor limits, ground models, the
step-climb geometry and success test, and the drive settings each scenario derives from its parameters.

Both the per-variant path (:mod:`rcast_jax.scenarios.mobility`, config objects) and the array-built path
(:mod:`rcast_jax.scenarios.arrays`, parameter arrays) read these, so the two cannot drift apart.
"""
from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from rcast_jax.contact import Coulomb, RigidPenalty
from rcast_jax.core.smath import xp_of
from rcast_jax.scenarios.rover_runs import DriveSettings
from rcast_jax.terramechanics import ModelSpec

DT = 5.0e-4                 # [s] explicit step of every full-rover scenario (stiff penalty contact needs it small)
STEP_MAX_TORQUE = 60.0      # [N m] wheel motor limit in the step climb (drives use DriveSettings.max_torque)
SOIL_SPEC = ModelSpec(effects=("grouser_thrust",), quad_order=8)  # order 8: 2e-7 relative quadrature error
SOIL_DAMPING = 300.0        # [N s/m] sinkage-rate damping per wheel (dissipation of the soil, SCM-like)
RIGID_STIFFNESS = 2.0e5     # [N/m] step-climb penalty contact
RIGID_DAMPING = 1.5e3       # [N s/m]
RIGID_V_SMOOTH = 0.02       # [m/s] Coulomb regularisation speed
STEP_EDGE_MARGIN = 0.05     # [m] front wheel rim to step face at t = 0
STEP_FIRST_FRACTION = 0.25  # lowest step of the grid / wheel diameter
SLOPE_MIN_SPEED = 0.25      # a slope is climbed at >= this fraction of the rim speed
AVERAGE_TIME = 1.5          # [s] metrics are means over the last min(AVERAGE_TIME, duration / 2)


def rigid_ground(mu) -> RigidPenalty:
    """Penalty contact with regularised Coulomb friction ``mu`` (the step climb's rigid ground)."""
    dtype = jnp.asarray(0.0).dtype
    return RigidPenalty(stiffness=jnp.asarray(RIGID_STIFFNESS, dtype), damping=jnp.asarray(RIGID_DAMPING, dtype),
                        tangential=Coulomb(mu=jnp.asarray(mu, dtype), v_smooth=jnp.asarray(RIGID_V_SMOOTH, dtype)))


def drive_settings(name: str, p: dict, record_every: int = 0) -> DriveSettings:
    """DriveSettings of scenario ``name`` from its validated parameters ``p``."""
    if name == "step_climb":
        return DriveSettings(dt=DT, duration=p["duration_s"], rim_speed=p["rim_speed_m_s"],
                             max_torque=STEP_MAX_TORQUE, record_every=record_every)
    return DriveSettings(dt=DT, duration=p["duration_s"], average_time=min(AVERAGE_TIME, 0.5 * p["duration_s"]),
                         rim_speed=p.get("rim_speed_m_s", 0.2), pull=(name == "drawbar_pull"),
                         record_every=record_every)


def step_fractions(p: dict) -> np.ndarray:
    """Grid of step heights / wheel diameter of the step climb."""
    return np.linspace(STEP_FIRST_FRACTION, p["max_height_over_diameter"], int(p["heights"]))


def step_rounds(p: dict) -> int:
    """Bisection rounds after the grid so that the climbable height is bracketed to
    ``resolution_over_diameter`` (0: the grid alone). The widest bracket the grid can leave is its
    spacing, or the first height when nothing is climbed (bracket [0, first])."""
    res = float(p.get("resolution_over_diameter", 0.0))
    fr = step_fractions(p)
    width = max(float(np.max(np.diff(fr))) if len(fr) > 1 else 0.0, float(fr[0]))
    return 0 if res <= 0.0 else max(0, math.ceil(math.log2(width / res)))


def step_edge(wheelbase, radius):
    """x of the step face for a rover whose rear wheel centres start at x = 0."""
    return wheelbase + radius + STEP_EDGE_MARGIN


def on_top(centres, edge, height, radius):
    """Every wheel ended on the upper level: centre past the face and above it by half a radius.
    ``centres`` (..., W, 3); ``edge``, ``height``, ``radius`` broadcast against (...)."""
    xp = xp_of(centres, edge, height, radius)
    e, h, r = (xp.asarray(v)[..., None] for v in (edge, height, radius))
    return xp.all((centres[..., 0] > e) & (centres[..., 2] > h + 0.5 * r), axis=-1)


def slope_gravity(g, angle_deg):
    """Gravity on flat ground equivalent to an incline of ``angle_deg`` rising towards +x (arrays)."""
    xp = xp_of(g, angle_deg)
    a = xp.deg2rad(angle_deg)
    return xp.stack([-g * xp.sin(a), 0.0 * g, -g * xp.cos(a)], axis=-1)
