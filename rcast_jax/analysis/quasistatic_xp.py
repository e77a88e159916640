"""Array form of the quasi-static rocker-bogie analysis (:mod:`rcast_jax.analysis.quasistatic`) in JAX:
jit, vmap over variants and differentiable in the geometry, masses and wheel radius.

The equations are those of the float64 numpy analysis (same pose, same lumped masses, same 4 x 4 system
M(mu) [N_r, N_m, N_f, 1]^T = 0); what differs is how the root of the cubic det M(mu) = 0 is found and
differentiated:

- roots: the cubic's coefficients follow exactly from four evaluations of det M (as in the numpy
  analysis); its sign changes on a fine grid of mu in ``MU_RANGE`` bracket the real roots (at most
  three), each is refined by bisection and two Newton steps on det M itself, and the root with all
  normal forces >= 0 and the smallest |mu| is kept (the numpy analysis's rule). No eigenvalue solver,
  so it runs on GPUs too.
- gradient: by the implicit function theorem, d mu / d theta = -(d det / d theta) / (d det / d mu) at the
  root. The root search runs on gradient-stopped values and one final Newton step on the live system
  carries exactly that derivative (the step itself is zero at the root).

Gradient trust: mu(theta) is smooth wherever the selected root is simple and the same root stays
selected; the step-climb requirement is a max over the points of the climb, which is smooth except where
the point that needs the most friction changes (a kink, a valid subgradient). ``tests/test_quasistatic.py``
checks values against the numpy analysis and gradients against central differences in float64.
"""
from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from rcast_jax.chassis.rocker_bogie import planar_wheel_centres, rot, solve_sin_cos_xp

MU_RANGE = (-5.0, 5.0)   # the numpy analysis's default search range
GRID = 2001              # grid points of mu over MU_RANGE (spacing 0.005) bracketing the roots
BISECTIONS = 40


def pose_for_heights(p, h_rear, h_middle, h_front):
    """(pitch, bogie angle, reachable) putting the wheel centres at the given heights (array form of
    :func:`rcast_jax.chassis.rocker_bogie.pose_for_heights`, the branch nearest the nominal pose)."""
    w = p.middle_wheel - p.front_wheel
    phi, ok1 = solve_sin_cos_xp(-w[0], w[1], h_middle - h_front)
    m_z = rot(phi, p.middle_wheel)[1]
    v = p.rear_wheel - p.bogie_pivot
    pitch, ok2 = solve_sin_cos_xp(-v[0], v[1], h_rear - h_middle + m_z)
    return pitch, phi - pitch, ok1 & ok2


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _system(p, gravity, pitch, bogie, alphas):
    """(contacts (3, 2), pivot_b (2,), n (3, 2), t (3, 2), grav (4,)): the geometry-only pieces of M(mu)."""
    c = planar_wheel_centres(p, pitch, bogie)
    centres = jnp.stack([c["rear"], c["middle"], c["front"]])
    pivot_b = c["pivot"]
    n = jnp.stack([-jnp.sin(alphas), jnp.cos(alphas)], axis=-1)
    t = jnp.stack([jnp.cos(alphas), jnp.sin(alphas)], axis=-1)
    contacts = centres - p.wheel_radius * n
    phi = pitch + bogie
    body = rot(pitch, jnp.stack([p.body_com[0], p.body_com[2]]))
    rocker = rot(pitch, p.rocker_com)
    bog = pivot_b + rot(phi, p.bogie_com)
    mass = jnp.stack([0.5 * p.body_mass, p.rocker_mass, p.wheel_mass, p.bogie_mass, p.wheel_mass, p.wheel_mass])
    pos = jnp.stack([body, rocker, centres[0], bog, centres[1], centres[2]])
    on_bogie = jnp.asarray([0.0, 0.0, 0.0, 1.0, 1.0, 1.0], dtype=mass.dtype)
    w = jnp.stack([jnp.zeros_like(mass), -mass * gravity], axis=-1)  # (6, 2)
    grav = jnp.stack([jnp.sum(w[:, 0]), jnp.sum(w[:, 1]), jnp.sum(_cross(pos, w)),
                      jnp.sum(on_bogie * _cross(pos - pivot_b[None, :], w))])
    return contacts, pivot_b, n, t, grav


def _matrix(mu, contacts, pivot_b, n, t, grav):
    e = n + mu * t  # (3, 2)
    bogie_rows = _cross(contacts - pivot_b[None, :], e) * jnp.asarray([0.0, 1.0, 1.0], dtype=e.dtype)
    cols = jnp.stack([e[:, 0], e[:, 1], _cross(contacts, e), bogie_rows])  # (4, 3)
    return jnp.concatenate([cols, grav[:, None]], axis=1)


def _normals(mat):
    """Least-squares N of M[:, :3] N = -M[:, 3] (consistent at a root)."""
    a, b = mat[:, :3], -mat[:, 3]
    return jnp.linalg.solve(a.T @ a, a.T @ b)


def solve(p, gravity, heights, alphas):
    """(mu, normal forces (3,), ok) of the quasi-static problem for params ``p`` (one variant), wheel
    heights (rear, middle, front) [m] above the ground and contact angles [rad]; ``ok`` is False where
    the pose is unreachable or no root in MU_RANGE has non-negative normal forces (mu is then NaN)."""
    r = p.wheel_radius
    h = jnp.asarray(heights) + r
    pitch, bogie, reach = pose_for_heights(p, h[0], h[1], h[2])
    live = _system(p, gravity, pitch, bogie, jnp.asarray(alphas, dtype=r.dtype))
    sys0 = jax.lax.stop_gradient(live)
    det = lambda mu, s: jnp.linalg.det(_matrix(mu, *s))  # noqa: E731
    dtype = r.dtype
    samples = jnp.asarray([-1.0, 0.0, 1.0, 2.0], dtype)
    dets = jax.vmap(lambda m: det(m, sys0))(samples)
    coeffs = jnp.linalg.solve(jnp.vander(samples, 4), dets)
    poly = lambda m: ((coeffs[0] * m + coeffs[1]) * m + coeffs[2]) * m + coeffs[3]  # noqa: E731
    grid = jnp.linspace(MU_RANGE[0], MU_RANGE[1], GRID, dtype=dtype)
    f = poly(grid)
    cross = (f[:-1] == 0.0) | (jnp.sign(f[:-1]) * jnp.sign(f[1:]) < 0.0)
    (idx,) = jnp.nonzero(cross, size=3, fill_value=0)
    found = jnp.arange(3) < jnp.sum(cross)

    def refine(i):
        lo, hi = grid[i], grid[i + 1]
        flo = poly(lo)

        def bis(_, b):
            lo, hi, flo = b
            mid = 0.5 * (lo + hi)
            fm = poly(mid)
            left = jnp.sign(fm) * jnp.sign(flo) <= 0.0
            return jnp.where(left, lo, mid), jnp.where(left, mid, hi), jnp.where(left, flo, fm)

        lo, hi, _ = jax.lax.fori_loop(0, BISECTIONS, bis, (lo, hi, flo))
        mu = 0.5 * (lo + hi)
        for _ in range(2):  # polish on det M itself (the cubic fit is exact up to rounding)
            d, dd = jax.value_and_grad(det)(mu, sys0)
            mu = mu - jnp.where(dd != 0.0, d / jnp.where(dd != 0.0, dd, 1.0), 0.0)
        normal = _normals(_matrix(mu, *sys0))
        ok = jnp.all(normal >= -1e-9 * jnp.abs(sys0[4][1]))
        return mu, ok

    mus, oks = jax.vmap(refine)(idx)
    oks = oks & found & (mus >= MU_RANGE[0]) & (mus <= MU_RANGE[1])
    k = jnp.argmin(jnp.where(oks, jnp.abs(mus), jnp.inf))
    mu0 = jax.lax.stop_gradient(mus[k])
    ok = oks[k] & reach
    # implicit-function step on the live system: value unchanged at the root, derivative -det_theta / det_mu
    d_live = det(mu0, live)
    d_mu = jax.grad(det)(mu0, sys0)
    mu = mu0 - d_live / jnp.where(d_mu != 0.0, d_mu, 1.0)
    normal = _normals(_matrix(mu, *live))
    nan = jnp.asarray(jnp.nan, dtype)
    return jnp.where(ok, mu, nan), jnp.where(ok, normal, nan), ok


def climb_contacts(radius, height, z):
    """Contact angle of the front wheel at bottom height ``z`` climbing a step of ``height`` (on the
    corner while height - z <= r, against the face below that); rear and middle wheels on the ground."""
    cos_a = jnp.clip((z + radius - height) / radius, -1.0, 1.0)
    alpha = jnp.where(height - z > radius, 0.5 * math.pi, jnp.arccos(cos_a))
    zero = 0.0 * z
    return jnp.stack([zero, zero, z]), jnp.stack([zero, zero, alpha])


def step_climb_mu_needed(p, gravity, height, points: int = 40):
    """Friction coefficient needed to lift the front wheels up a step of ``height`` [m]: the max over
    ``points`` positions of the climb (front wheel against the face, then on the corner) of the mu of
    static equilibrium (array form of :func:`rcast_jax.scenarios.mobility.step_climb_mu_needed`); NaN
    where any position has no equilibrium."""
    dtype = p.wheel_radius.dtype
    zs = height * jnp.linspace(0.0, 1.0, points + 2, dtype=dtype)[1:-1]

    def one(z):
        hts, alphas = climb_contacts(p.wheel_radius, height, z)
        mu, _, ok = solve(p, gravity, hts, alphas)
        return mu, ok

    mus, oks = jax.vmap(one)(zs)
    return jnp.where(jnp.all(oks), jnp.max(jnp.where(oks, mus, -jnp.inf)), jnp.nan)
