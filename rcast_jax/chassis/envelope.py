"""Static geometry of a posed rover (the flat-ground pose of the tip-over scenario): ground clearance,
wheelbase, track and the stowed envelope, from body positions and the chassis orientation.

One xp-generic function, so the per-variant path (C MuJoCo kinematics, numpy) and the array path (MJX
kinematics, JAX: differentiable, vmapped) compute the same numbers:

- ground clearance: the lowest of the chassis box's corners and of the frame bodies' origins (rocker,
  bogie and leg pivots; not the wheels, nor bodies mounted inside a wheel such as steering hubs) above the
  ground plane under the wheels;
- wheelbase: front minus rear wheel-centre x; track: left minus right wheel-centre y;
- stowed envelope: the axis-aligned box around the wheels (radius, width), the chassis box and the pivots:
  length (x), width (y), height above the ground.

min/max make these piecewise linear in the geometry (a kink where the extreme point changes).
"""
from __future__ import annotations

import numpy as np

from rcast_jax.core.smath import xp_of

_CORNERS = np.array([[sx, sy, sz] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5) for sz in (-0.5, 0.5)])


def static_geometry(xpos, chassis_rot, chassis_body: int, wheel_bodies, frame_bodies, radius, width, body_com,
                    body_size) -> dict:
    """``xpos`` (nbody, 3) body positions, ``chassis_rot`` (3, 3) chassis orientation (columns: body axes in
    the world), body index lists, wheel ``radius`` / ``width``, chassis box centre ``body_com`` and full size
    ``body_size`` in the chassis frame. Returns metrics in m."""
    xp = xp_of(xpos, radius, body_size)
    wc = xpos[np.asarray(wheel_bodies)]
    ground = xp.mean(wc[:, 2]) - radius
    local = body_com[None, :] + xp.asarray(_CORNERS) * body_size[None, :]
    box = xpos[chassis_body][None, :] + local @ chassis_rot.T
    org = xpos[np.asarray(frame_bodies)]
    hw = 0.5 * width
    xs = xp.concatenate([wc[:, 0] - radius, wc[:, 0] + radius, box[:, 0], org[:, 0]])
    ys = xp.concatenate([wc[:, 1] - hw, wc[:, 1] + hw, box[:, 1], org[:, 1]])
    zs = xp.concatenate([wc[:, 2] + radius, box[:, 2], org[:, 2]])
    # bodies inside a wheel (hub-mounted steering or knee bodies) are not under the frame: not clearance
    dist = xp.sqrt(xp.min(xp.sum((org[:, None, :] - wc[None, :, :]) ** 2, axis=-1), axis=1))
    under = xp.where(dist > radius, org[:, 2], xp.inf)
    return {"ground_clearance_m": xp.minimum(xp.min(box[:, 2]), xp.min(under)) - ground,
            "wheelbase_m": xp.max(wc[:, 0]) - xp.min(wc[:, 0]), "track_m": xp.max(wc[:, 1]) - xp.min(wc[:, 1]),
            "stowed_length_m": xp.max(xs) - xp.min(xs), "stowed_width_m": xp.max(ys) - xp.min(ys),
            "stowed_height_m": xp.max(zs) - ground}


def frame_bodies(layout, nbody: int) -> tuple:
    """Bodies of the frame whose origins count for the clearance: all but the world and the wheels."""
    wheels = set(int(w) for w in layout.wheel_body)
    return tuple(i for i in range(1, nbody) if i not in wheels)
