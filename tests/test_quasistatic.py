"""Quasi-static rocker-bogie analysis against an independent formulation.

Reference: separate free bodies (rocker + half body + rear wheel; bogie + middle + front wheels) with
the bogie-pivot force (Bx, Bz) as unknowns, six equations in (N_r, N_m, N_f, mu, Bx, Bz), solved by
scipy's hybrid Newton method; the geometry is solved numerically from the wheel-height equations
(not the module's closed form). Written here from the problem statement only.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rcast_jax.analysis import quasistatic as qs
from tests.optional import LazyModule

scipy_optimize = LazyModule("scipy.optimize")  # only the free-body references need scipy

REL_TOL = 1e-8  # issue requirement: the two methods agree to 1e-8


def _R(q, p):
    # hinge about +y, MuJoCo sign: x' = x cos q + z sin q, z' = -x sin q + z cos q
    return np.array([p[0] * math.cos(q) + p[1] * math.sin(q), -p[0] * math.sin(q) + p[1] * math.cos(q)])


def reference(cfg, heights, alphas):
    r, g = cfg.wheel_radius, cfg.gravity
    H = np.asarray(heights) + r

    def geom(x):
        pitch, phi, h0 = x  # phi: absolute bogie angle, h0: pivot height
        rear = _R(pitch, cfg.rear_wheel)
        piv = _R(pitch, cfg.bogie_pivot)
        mid = piv + _R(phi, cfg.middle_wheel)
        fro = piv + _R(phi, cfg.front_wheel)
        return rear, piv, mid, fro, h0

    def geo_res(x):
        rear, piv, mid, fro, h0 = geom(x)
        return [h0 + rear[1] - H[0], h0 + mid[1] - H[1], h0 + fro[1] - H[2]]

    sol = scipy_optimize.fsolve(geo_res, [0.0, 0.0, 0.0], xtol=1e-12, full_output=True)
    x = sol[0]
    assert np.max(np.abs(geo_res(x))) < 1e-13
    rear, piv, mid, fro, _ = geom(x)
    pitch, phi = x[0], x[1]
    centres = [rear, mid, fro]
    n = [np.array([-math.sin(a), math.cos(a)]) for a in alphas]
    t = [np.array([math.cos(a), math.sin(a)]) for a in alphas]
    cp = [c - r * nn for c, nn in zip(centres, n)]
    cross = lambda a, b: a[0] * b[1] - a[1] * b[0]  # noqa: E731
    body = _R(pitch, (cfg.body_com[0], cfg.body_com[2]))
    rock = _R(pitch, cfg.rocker_com)
    bog = piv + _R(phi, cfg.bogie_com)
    A = [(0.5 * cfg.body_mass, body), (cfg.rocker_mass, rock), (cfg.wheel_mass, rear)]
    B = [(cfg.bogie_mass, bog), (cfg.wheel_mass, mid), (cfg.wheel_mass, fro)]

    def res(u):
        Nr, Nm, Nf, mu, bx, bz = u
        fr, fm, ff = (Nr * (n[0] + mu * t[0]), Nm * (n[1] + mu * t[1]), Nf * (n[2] + mu * t[2]))
        pb = np.array([bx, bz])  # force of the bogie on the rocker, at the pivot
        out = []
        # free body A about the rocker pivot (origin)
        fa = fr + pb + sum(np.array([0, -m * g]) for m, _ in A)
        out += [fa[0], fa[1], cross(cp[0], fr) + cross(piv, pb) + sum(cross(x, [0, -m * g]) for m, x in A)]
        # free body B about the bogie pivot
        fb = fm + ff - pb + sum(np.array([0, -m * g]) for m, _ in B)
        out += [fb[0], fb[1], cross(cp[1] - piv, fm) + cross(cp[2] - piv, ff)
                + sum(cross(x - piv, [0, -m * g]) for m, x in B)]
        return out

    W = cfg.gravity * (0.5 * cfg.body_mass + cfg.rocker_mass + cfg.bogie_mass + 3 * cfg.wheel_mass)
    u0 = [W / 3, W / 3, W / 3, 0.3, 0.0, -W / 2]
    u = scipy_optimize.fsolve(res, u0, xtol=1e-12)
    assert np.max(np.abs(res(u))) < 1e-9 * W
    return u[3], u[:3], pitch, phi - pitch


@pytest.mark.parametrize("z", [0.295, 0.27, 0.22, 0.18, 0.176, 0.15, 0.08, 0.01])
def test_step_descent_matches_free_body_reference(rb_val, z):
    heights, alphas = qs.step_descent_contacts(rb_val, z, 0.30)
    got = qs.solve(rb_val, heights, alphas)
    mu, normal, pitch, bogie = reference(rb_val, heights, alphas)
    W = normal.sum()
    assert got.mu == pytest.approx(mu, rel=REL_TOL, abs=REL_TOL)
    np.testing.assert_allclose(got.normal, normal, rtol=REL_TOL, atol=REL_TOL * W)
    assert got.pitch == pytest.approx(pitch, abs=1e-10)
    assert got.bogie_angle == pytest.approx(bogie, abs=1e-10)
    assert got.residual < 1e-9 * W


@pytest.mark.parametrize("heights,alphas", [
    ((0.0, 0.05, 0.0), (0.0, 0.0, 0.0)),
    ((0.0, 0.0, 0.10), (0.0, 0.0, 0.7)),           # front wheel against a step ahead
    ((0.02, -0.03, 0.06), (0.2, -0.1, 0.4)),
])
def test_general_terrain_matches_reference(rb_val, heights, alphas):
    got = qs.solve(rb_val, heights, alphas)
    mu, normal, *_ = reference(rb_val, heights, alphas)
    assert got.mu == pytest.approx(mu, rel=REL_TOL, abs=REL_TOL)
    np.testing.assert_allclose(got.normal, normal, rtol=REL_TOL, atol=REL_TOL * normal.sum())


def test_flat_ground_needs_no_friction_and_loads_sum_to_weight(rb_val):
    res = qs.solve(rb_val, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    W_side = rb_val.gravity * rb_val.total_mass / 2
    assert abs(res.mu) < 1e-12
    assert res.normal.sum() == pytest.approx(W_side, rel=1e-12)
    # bogie lever rule (hand calculation): moments about B of the bogie and its wheels
    b = rb_val
    m_x, f_x = b.middle_wheel[0], b.front_wheel[0]
    w_b = b.gravity * (b.bogie_mass * b.bogie_com[0] + b.wheel_mass * (m_x + f_x))
    Nm, Nf = res.normal[1], res.normal[2]
    assert Nm * m_x + Nf * f_x == pytest.approx(w_b, rel=1e-12)


def test_mu_is_zero_on_top_and_positive_on_the_way_down(rb_val):
    zs = np.linspace(0.3, 0.0, 31)
    mu = qs.step_descent_curve(rb_val, zs, 0.30)
    assert abs(mu[0]) < 1e-12 and np.all(mu[1:] > 0)
