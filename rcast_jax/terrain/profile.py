"""Piecewise-linear profile terrains: flat, step up/down, slope (uniform across y).

The terrain surface is z = h(x): a polyline of K vertices ``(x_k, z_k)`` ordered by increasing x,
vertical segments allowed (step faces). Solid ground lies to the *right* of the direction of travel
along the polyline, so a segment's outward normal is its direction rotated by +90 degrees.

Wheel contact (the wheel is a thin rigid disc in its plane, as in the RCAST paper's penalty contact):
every contact candidate is either a segment (a surface patch: the disc's deepest rim point below it)
or a convex vertex (a step edge, a line along y, touched where it pierces the wheel plane). For an
upright wheel this is exactly "the nearest point of the terrain profile" to the wheel centre. Concave
corners never need a candidate: there, the two segments already give the two contacts of a wheel
wedged in the corner. Candidates are a fixed-size set (static shape), each with its penetration depth,
contact point and unit normal (pointing out of the terrain, towards the wheel); inactive candidates
carry depth 0 and ``active = 0``.
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from rcast_jax.core.pytree import pytree_dataclass, static_field
from rcast_jax.core.smath import cross, safe_norm

# Half-length of the outer segments [m]: a profile is extended this far beyond its first and last
# vertex; far larger than any rover, small enough to keep float32 distances accurate to ~1e-4 m.
FAR = 200.0


@pytree_dataclass
class Contacts:
    """Fixed-size set of wheel-terrain contact candidates (C = n_segments + n_interior_vertices).

    Attributes:
      depth: (C,) penetration depth [m], >= 0 (0 for inactive candidates).
      point: (C, 3) contact point on the terrain, world frame [m].
      normal: (C, 3) unit normal, from the contact point towards the wheel centre (world frame).
      active: (C,) 1.0 where the candidate touches the wheel, else 0.0.
    """

    depth: jnp.ndarray
    point: jnp.ndarray
    normal: jnp.ndarray
    active: jnp.ndarray


@pytree_dataclass
class ProfileTerrain:
    """Terrain surface z = h(x), a polyline in the world x-z plane, uniform in y.

    Attributes:
      vertices: (K, 2) polyline vertices ``(x [m], z [m])``, x non-decreasing. Leaves: differentiable
        and batchable (step height, edge position, slope angle all live here).
      kind: static label used in reports ('flat', 'step', 'slope', 'profile').
    """

    vertices: jnp.ndarray
    kind: str = static_field(default="profile")

    # ------------------------------------------------------------------ geometry in the world x-z plane
    def _segments(self):
        v = jnp.asarray(self.vertices)
        return v[:-1], v[1:]

    def height(self, x, y=None):
        """Surface height h(x) [m] (upper envelope where a vertical face makes it multi-valued)."""
        del y  # uniform across y
        a, b = self._segments()
        dx = b[:, 0] - a[:, 0]
        nonvert = jnp.abs(dx) > 1e-12
        u = (x - a[:, 0]) / jnp.where(nonvert, dx, 1.0)
        inside = nonvert & (u >= 0.0) & (u <= 1.0)
        h = a[:, 1] + jnp.clip(u, 0.0, 1.0) * (b[:, 1] - a[:, 1])
        return jnp.max(jnp.where(inside, h, -jnp.inf))

    def normal(self, x, y=None):
        """Unit outward surface normal (3,) at x, of the non-vertical segment that gives ``height``."""
        del y
        a, b = self._segments()
        dx = b[:, 0] - a[:, 0]
        dz = b[:, 1] - a[:, 1]
        nonvert = jnp.abs(dx) > 1e-12
        u = (x - a[:, 0]) / jnp.where(nonvert, dx, 1.0)
        inside = nonvert & (u >= 0.0) & (u <= 1.0)
        h = jnp.where(inside, a[:, 1] + jnp.clip(u, 0.0, 1.0) * dz, -jnp.inf)
        k = jnp.argmax(h)
        length = jnp.sqrt(dx[k] ** 2 + dz[k] ** 2)
        return jnp.array([-dz[k], 0.0, dx[k]]) / length

    # ------------------------------------------------------------------ wheel contact
    def wheel_contacts(self, center, axle, radius) -> Contacts:
        """Contacts of a thin rigid disc (centre (3,), unit axle (3,), radius [m]) with the surface.

        Segments (surface patches, uniform in y): the disc's deepest rim point along the segment's
        outward normal m (in x-z) is its support point, p = c - r (f (f.m) + e (e.m)) / k with
        k = sqrt((f.m)^2 + (e.m)^2) and (f, e) the disc's in-plane forward / up axes; the depth is
        r k - (c - a).m along m. For an upright wheel this is r minus the centre's distance to the line.
        Convex vertices (step edges, lines along y): the edge pierces the wheel plane at P; the depth is
        r - |c - P| and the normal is c - P with its along-edge (y) part removed.
        Returns a :class:`Contacts` of static size ``n_segments + n_vertices - 2``.
        """
        center = jnp.asarray(center)
        axle = jnp.asarray(axle)
        z_hat = jnp.array([0.0, 0.0, 1.0], dtype=center.dtype)
        f = cross(axle, z_hat)
        f = f / jnp.maximum(safe_norm(f), 1e-9)  # guard: a vertical axle (rover on its side) has no forward axis
        e = cross(f, axle)
        v = jnp.asarray(self.vertices)
        c2 = jnp.stack([center[0], center[2]])
        f2 = jnp.stack([f[0], f[2]])
        e2 = jnp.stack([e[0], e[2]])

        # --- segments: support point of the disc along -m
        a, b = v[:-1], v[1:]
        d = b - a
        seg_len2 = jnp.sum(d * d, axis=-1)
        seg_len = jnp.sqrt(jnp.maximum(seg_len2, 1e-30))  # guard: zero-length segments never activate
        tdir = d / seg_len[:, None]
        m = jnp.stack([-tdir[:, 1], tdir[:, 0]], axis=-1)  # outward normal (solid on the right)
        fm = m @ f2
        em = m @ e2
        k = jnp.sqrt(fm * fm + em * em)
        k_safe = jnp.maximum(k, 1e-9)  # guard: k = 0 only for a disc edge-on to the surface normal
        rim = center[None, :] - radius * (fm[:, None] * f[None, :] + em[:, None] * e[None, :]) / k_safe[:, None]
        rim2 = jnp.stack([rim[:, 0], rim[:, 2]], axis=-1)
        sd_centre = jnp.sum((c2[None, :] - a) * m, axis=-1)
        depth_seg = radius * k - sd_centre
        u = jnp.sum((rim2 - a) * tdir, axis=-1) / seg_len
        act_seg = (u >= 0.0) & (u < 1.0) & (sd_centre > -radius) & (depth_seg > 0.0) & (seg_len2 > 1e-20)
        normal_seg = jnp.stack([m[:, 0], jnp.zeros_like(m[:, 0]), m[:, 1]], axis=-1)
        point_seg = rim

        # --- interior vertices (edges along y); only convex ones (solid angle < 180 deg) can be contacts
        d_in = v[1:-1] - v[:-2]
        d_out = v[2:] - v[1:-1]
        turn = d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0]
        convex = turn < 0.0
        vv = v[1:-1]
        rel = c2[None, :] - vv
        # vertex region: at/after the end of the incoming (u_in >= 1) and strictly before the start of the
        # outgoing segment (u_out < 0); segments are half-open [0, 1), so no point is counted twice
        in_region = (jnp.sum(rel * d_in, axis=-1) >= 0.0) & (jnp.sum(rel * d_out, axis=-1) < 0.0)
        ay = axle[1]
        ok_y = jnp.abs(ay) > 1e-6  # guard: an edge parallel to the wheel plane never pierces it
        y_p = center[1] + jnp.sum(rel * jnp.stack([axle[0], axle[2]])[None, :], axis=-1) / jnp.where(ok_y, ay, 1.0)
        pierce = jnp.stack([vv[:, 0], y_p, vv[:, 1]], axis=-1)
        dvec = center[None, :] - pierce
        dist_v = safe_norm(dvec)
        depth_v = radius - dist_v
        act_v = convex & in_region & (depth_v > 0.0) & ok_y
        nxz = jnp.stack([dvec[:, 0], jnp.zeros_like(dvec[:, 0]), dvec[:, 2]], axis=-1)
        normal_v = nxz / jnp.maximum(safe_norm(nxz), 1e-12)[:, None]  # guard: centre exactly on the edge line

        depth = jnp.concatenate([depth_seg, depth_v])
        active = jnp.concatenate([act_seg, act_v])
        normal = jnp.concatenate([normal_seg, normal_v], axis=0)
        point = jnp.concatenate([point_seg, pierce], axis=0)
        activef = active.astype(center.dtype)
        return Contacts(depth=jnp.where(active, depth, 0.0), point=point, normal=normal, active=activef)


# ---------------------------------------------------------------------- factories
def from_profile(points, kind: str = "profile") -> ProfileTerrain:
    """Terrain from polyline points [(x, z), ...] with x non-decreasing; extended flat-ish by FAR.

    The first and last segments are prolonged to +-FAR along their own direction (horizontal if
    the end segment is vertical).
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
        raise ValueError("profile needs at least two (x, z) points")
    if np.any(np.diff(pts[:, 0]) < 0):
        raise ValueError("profile x coordinates must be non-decreasing")
    return ProfileTerrain(vertices=jnp.asarray(pts), kind=kind)


def flat(height: float = 0.0) -> ProfileTerrain:
    """Flat ground at z = height [m]."""
    return ProfileTerrain(vertices=jnp.array([[-FAR, height], [0.0, height], [FAR, height]]), kind="flat")


def step(height: float, edge_x: float = 0.0, upper: str = "+x", base: float = 0.0) -> ProfileTerrain:
    """A rigid step of ``height`` [m] with its vertical face at x = ``edge_x`` [m].

    ``upper='+x'``: the upper level (z = base + height) is at x >= edge_x (a step *up* for a rover
    driving towards +x, a step *down* for one backing towards -x); ``upper='-x'``: the mirror case.
    """
    if upper not in ("+x", "-x"):
        raise ValueError("upper must be '+x' or '-x'")
    lo, hi = base, base + height
    if upper == "+x":
        pts = [[-FAR, lo], [edge_x, lo], [edge_x, hi], [FAR, hi]]
    else:
        pts = [[-FAR, hi], [edge_x, hi], [edge_x, lo], [FAR, lo]]
    return ProfileTerrain(vertices=jnp.asarray(pts, dtype=float), kind="step")


def slope(angle_rad: float, start_x: float = 0.0, base: float = 0.0) -> ProfileTerrain:
    """Flat ground at ``base`` for x < start_x, then a plane rising at ``angle_rad`` towards +x."""
    length = FAR
    pts = [[-FAR, base], [start_x, base],
           [start_x + length * np.cos(angle_rad), base + length * np.sin(angle_rad)]]
    return ProfileTerrain(vertices=jnp.asarray(pts, dtype=float), kind="slope")
