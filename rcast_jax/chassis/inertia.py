"""Principal inertias of simple shapes about their own centre [kg m^2] (work with numpy or jax)."""
from __future__ import annotations

from rcast_jax.core.smath import xp_of


def box(mass, lx, ly, lz):
    """Solid box with edge lengths (lx, ly, lz) [m] along the body axes: (Ixx, Iyy, Izz)."""
    xp = xp_of(mass, lx, ly, lz)
    return xp.stack([
        mass * (ly ** 2 + lz ** 2) / 12.0,
        mass * (lx ** 2 + lz ** 2) / 12.0,
        mass * (lx ** 2 + ly ** 2) / 12.0,
    ])


def cylinder_y(mass, radius, width):
    """Solid cylinder with its axis along body y: (Ixx, Iyy, Izz); Iyy = m r^2 / 2."""
    xp = xp_of(mass, radius, width)
    i_diam = mass * (3.0 * radius ** 2 + width ** 2) / 12.0
    return xp.stack([i_diam, 0.5 * mass * radius ** 2, i_diam])


def link_box(mass, points_xz, thickness):
    """Inertia of a planar link modelled as a solid box spanning its joint points.

    The box covers the bounding rectangle of ``points_xz`` (its joints and wheel axles, (P, 2) in the
    link's x-z plane) with the given ``thickness`` [m] across y and at least ``thickness`` in x and z.
    A documented approximation: the link's mass and centre of mass are given; only its rotational
    inertia comes from this shape.
    """
    xp = xp_of(mass, points_xz, thickness)
    pts = xp.asarray(points_xz)
    lx = xp.maximum(xp.max(pts[:, 0]) - xp.min(pts[:, 0]), thickness)
    lz = xp.maximum(xp.max(pts[:, 1]) - xp.min(pts[:, 1]), thickness)
    return box(mass, lx, thickness, lz)
