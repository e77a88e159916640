"""Wheel-terrain contact geometry against analytic solutions."""
from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rcast_jax import terrain as T

R = 0.125
Y = np.array([0.0, 1.0, 0.0])
TOL = 1e-12  # float64 geometry: exact up to rounding


def active(c):
    a = np.asarray(c.active) > 0
    return np.asarray(c.depth)[a], np.asarray(c.point)[a], np.asarray(c.normal)[a]


def test_flat_ground_depth_point_normal():
    c = T.flat(0.2).wheel_contacts(jnp.array([1.0, 0.3, 0.2 + R - 0.01]), jnp.asarray(Y), R)
    depth, point, normal = active(c)
    assert depth.shape == (1,)
    np.testing.assert_allclose(depth, [0.01], atol=TOL)
    np.testing.assert_allclose(point[0], [1.0, 0.3, 0.19], atol=TOL)  # deepest rim point
    np.testing.assert_allclose(normal[0], [0, 0, 1], atol=TOL)


@pytest.mark.parametrize("yaw", [0.0, 0.4, -1.2, math.pi])
def test_yawed_wheel_on_flat(yaw):
    axle = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    c = T.flat(0.0).wheel_contacts(jnp.array([0.0, 0.0, R - 0.004]), jnp.asarray(axle), R)
    depth, point, normal = active(c)
    np.testing.assert_allclose(depth, [0.004], atol=TOL)
    np.testing.assert_allclose(normal[0], [0, 0, 1], atol=1e-12)


@pytest.mark.parametrize("roll", [0.1, 0.5, -0.7])
def test_rolled_wheel_lowest_rim_point(roll):
    """A disc tilted by `roll` about x reaches down r cos(roll) below its centre."""
    axle = np.array([0.0, math.cos(roll), math.sin(roll)])
    h = 0.09
    c = T.flat(0.0).wheel_contacts(jnp.array([0.0, 0.0, h]), jnp.asarray(axle), R)
    depth, point, normal = active(c)
    np.testing.assert_allclose(depth, [R * math.cos(roll) - h], atol=TOL)
    # lowest rim point: centre + r * (in-plane unit vector closest to -z)
    down = np.array([0.0, math.sin(roll), -math.cos(roll)])
    np.testing.assert_allclose(point[0], np.array([0, 0, h]) + R * down, atol=1e-12)
    np.testing.assert_allclose(normal[0], [0, 0, 1], atol=1e-12)


@pytest.mark.parametrize("yaw", [0.3, -0.9])
def test_yawed_wheel_on_slope_dips_less(yaw):
    """Thin disc yawed by psi on a slope a: support depth along the normal is r sqrt(cos^2 psi sin^2 a + cos^2 a)."""
    a = math.radians(20.0)
    s = T.slope(a, start_x=-5.0)
    n = np.array([-math.sin(a), 0, math.cos(a)])
    centre = np.array([0.5, 0.0, float(s.height(0.5))]) + 0.1 * n
    axle = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    depth, point, normal = active(s.wheel_contacts(jnp.asarray(centre), jnp.asarray(axle), R))
    k = math.sqrt(math.cos(yaw) ** 2 * math.sin(a) ** 2 + math.cos(a) ** 2)
    np.testing.assert_allclose(depth, [R * k - 0.1], atol=1e-12)
    # the rim point lies on the disc
    np.testing.assert_allclose(np.linalg.norm(point[0] - centre), R, atol=1e-12)
    np.testing.assert_allclose(np.dot(point[0] - centre, axle), 0.0, atol=1e-12)


def test_step_corner_and_face():
    d = 0.3
    terr = T.step(d, edge_x=0.0, upper="+x")
    # on the corner: centre left of the edge and above the corner height
    xc, zc = -0.06, d + 0.1
    c = terr.wheel_contacts(jnp.array([xc, 0.0, zc]), jnp.asarray(Y), R)
    depth, point, normal = active(c)
    dist = math.hypot(xc, zc - d)
    np.testing.assert_allclose(depth, [R - dist], atol=TOL)
    np.testing.assert_allclose(point[0], [0, 0, d], atol=TOL)
    np.testing.assert_allclose(normal[0], np.array([xc, 0, zc - d]) / dist, atol=TOL)
    # against the vertical face, below the corner
    c = terr.wheel_contacts(jnp.array([-R + 0.002, 0.0, d - 0.05]), jnp.asarray(Y), R)
    depth, point, normal = active(c)
    np.testing.assert_allclose(depth, [0.002], atol=TOL)
    np.testing.assert_allclose(normal[0], [-1, 0, 0], atol=TOL)
    np.testing.assert_allclose(point[0], [0.002, 0, d - 0.05], atol=TOL)  # the rim point (0.002 into the face)


def test_wheel_wedged_in_concave_corner_has_two_contacts():
    terr = T.step(0.3, edge_x=0.0, upper="+x")  # a step up for a rover driving towards +x
    c = terr.wheel_contacts(jnp.array([-R + 0.003, 0.0, R - 0.001]), jnp.asarray(Y), R)
    depth, point, normal = active(c)
    order = np.argsort(normal[:, 0])
    np.testing.assert_allclose(depth[order], [0.003, 0.001], atol=TOL)
    np.testing.assert_allclose(normal[order], [[-1, 0, 0], [0, 0, 1]], atol=TOL)


def test_no_contact_in_the_air_and_heights():
    terr = T.step(0.3, edge_x=0.0, upper="+x")
    c = terr.wheel_contacts(jnp.array([-1.0, 0.0, 0.5]), jnp.asarray(Y), R)
    assert float(jnp.sum(c.active)) == 0.0 and float(jnp.sum(c.depth)) == 0.0
    assert float(terr.height(-1.0)) == 0.0 and float(terr.height(1.0)) == pytest.approx(0.3)
    s = T.slope(math.radians(20.0), start_x=0.0)
    assert float(s.height(1.0)) == pytest.approx(math.tan(math.radians(20.0)))
    np.testing.assert_allclose(np.asarray(s.normal(1.0)), [-math.sin(math.radians(20)), 0, math.cos(math.radians(20))],
                               atol=1e-12)


def test_slope_contact_depth():
    a = math.radians(15.0)
    s = T.slope(a, start_x=-5.0)
    x = 1.0
    hc = s.height(x)
    gap = 0.1  # centre height above the surface, measured along the normal
    n = np.array([-math.sin(a), 0, math.cos(a)])
    centre = np.array([x, 0.0, float(hc)]) + gap * n
    depth, point, normal = active(s.wheel_contacts(jnp.asarray(centre), jnp.asarray(Y), R))
    np.testing.assert_allclose(depth, [R - gap], atol=1e-12)
    np.testing.assert_allclose(normal[0], n, atol=1e-12)


def test_contact_depth_gradients_are_finite_everywhere():
    terr = T.step(0.3, edge_x=0.0, upper="+x")

    def total_depth(c):
        return jnp.sum(terr.wheel_contacts(c, jnp.asarray(Y), R).depth)

    for centre in ([-0.05, 0, 0.4], [-0.1249, 0, 0.3], [0.2, 0, 0.42], [-0.124, 0, 0.1], [0.0, 0.0, 0.5]):
        g = jax.grad(total_depth)(jnp.asarray(centre, dtype=float))
        assert np.all(np.isfinite(np.asarray(g))), centre
