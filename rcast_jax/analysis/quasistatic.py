"""Quasi-static analysis of a planar rocker-bogie (RCAST paper, section 3, steps 1-5).

One side of the rover carries half of the body, whose pitch equals the rocker pitch (in the
symmetric planar case the differential keeps both rocker joints at zero). Float64 numpy throughout.

1. Wheel heights z_i (bottom of wheel above the nominal ground plane), i = rear, middle, front.
2. Contact angles alpha_i: the contact normal is n_i = (-sin alpha_i, cos alpha_i) (alpha > 0: the
   contact point lies ahead of the wheel centre, as for a rear wheel on a step corner or a front
   wheel against a step face); tangent t_i = (cos alpha_i, sin alpha_i).
3. Geometry: rocker pitch and bogie angle from the three wheel-centre heights z_i + r (two
   trigonometric equations, see :func:`rcast_jax.chassis.rocker_bogie.pose_for_heights`).
4. Tractive forces F_i = mu N_i along t_i.
5. Equilibrium of the whole side (forces x, z; moment about the rocker pivot) and of the bogie
   (moment about its pivot B): four equations, linear in N for given mu,

       M(mu) [N_r, N_m, N_f, 1]^T = 0,

   so mu is a root of the cubic det M(mu) = 0 (its coefficients follow exactly from four
   evaluations); N then solves the linear system.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from rcast_jax.chassis.rocker_bogie import RockerBogieConfig, planar_wheel_centres, pose_for_heights, rot

WHEELS = ("rear", "middle", "front")


@dataclasses.dataclass(frozen=True)
class QuasiStaticResult:
    """Solution of the planar quasi-static problem (rover frame centred on the rocker pivot).

    Attributes:
      mu: friction coefficient needed for static equilibrium [-].
      normal: (3,) normal forces N_r, N_m, N_f on one side [N].
      pitch: rocker (= body) pitch [rad], MuJoCo sign (positive nose-down).
      bogie_angle: bogie joint angle relative to the rocker [rad].
      centres: (3, 2) wheel centres (x, z) relative to the rocker pivot [m].
      contacts: (3, 2) contact points relative to the rocker pivot [m].
      residual: max |equation residual| of the 4 equilibrium equations [N or N m].
    """

    mu: float
    normal: np.ndarray
    pitch: float
    bogie_angle: float
    centres: np.ndarray
    contacts: np.ndarray
    residual: float


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def side_masses(cfg: RockerBogieConfig, pitch: float, bogie_angle: float):
    """(mass [kg], position (x, z) rel. rocker pivot, belongs-to-bogie flag) of each lumped mass."""
    c = planar_wheel_centres(cfg, pitch, bogie_angle)
    phi = pitch + bogie_angle
    body = rot(pitch, np.array([cfg.body_com[0], cfg.body_com[2]]))
    rocker = rot(pitch, np.asarray(cfg.rocker_com))
    bogie = np.asarray(c["pivot"]) + rot(phi, np.asarray(cfg.bogie_com))
    return [
        (0.5 * cfg.body_mass, np.asarray(body), False),
        (cfg.rocker_mass, np.asarray(rocker), False),
        (cfg.wheel_mass, np.asarray(c["rear"]), False),
        (cfg.bogie_mass, np.asarray(bogie), True),
        (cfg.wheel_mass, np.asarray(c["middle"]), True),
        (cfg.wheel_mass, np.asarray(c["front"]), True),
    ]


def _system(cfg, pitch, bogie_angle, alphas):
    """Pieces of M(mu): geometry-only arrays."""
    c = planar_wheel_centres(cfg, pitch, bogie_angle)
    centres = np.array([c[w] for w in WHEELS], dtype=float)
    pivot_b = np.asarray(c["pivot"], dtype=float)
    n = np.array([[-math.sin(a), math.cos(a)] for a in alphas])
    t = np.array([[math.cos(a), math.sin(a)] for a in alphas])
    contacts = centres - cfg.wheel_radius * n
    g = cfg.gravity
    masses = side_masses(cfg, pitch, bogie_angle)
    grav = np.zeros(4)
    for m, x, on_bogie in masses:
        w = np.array([0.0, -m * g])
        grav[0] += w[0]
        grav[1] += w[1]
        grav[2] += _cross(x, w)
        if on_bogie:
            grav[3] += _cross(x - pivot_b, w)
    return centres, contacts, pivot_b, n, t, grav


def _matrix(mu, contacts, pivot_b, n, t, grav):
    mat = np.zeros((4, 4))
    for i in range(3):
        e = n[i] + mu * t[i]
        mat[0, i] = e[0]
        mat[1, i] = e[1]
        mat[2, i] = _cross(contacts[i], e)
        mat[3, i] = _cross(contacts[i] - pivot_b, e) if i > 0 else 0.0
    mat[:, 3] = grav
    return mat


def solve(cfg: RockerBogieConfig, heights, alphas, mu_range=(-5.0, 5.0)) -> QuasiStaticResult:
    """Quasi-static mu and normal forces for wheel heights ``heights`` [m] and contact angles ``alphas`` [rad].

    Heights are the wheel bottoms above the nominal ground plane (rear, middle, front). Among the real
    roots of det M(mu) = 0 in ``mu_range``, the one with all N_i >= 0 and smallest |mu| is returned.
    """
    r = cfg.wheel_radius
    h = [float(z) + r for z in heights]
    pitch, bogie_angle = pose_for_heights(cfg, h[0], h[1], h[2])
    centres, contacts, pivot_b, n, t, grav = _system(cfg, pitch, bogie_angle, alphas)
    # det M(mu) is a cubic: fit its coefficients exactly from 4 evaluations.
    samples = np.array([-1.0, 0.0, 1.0, 2.0])
    dets = np.array([np.linalg.det(_matrix(m, contacts, pivot_b, n, t, grav)) for m in samples])
    coeffs = np.linalg.solve(np.vander(samples, 4), dets)
    roots = np.roots(coeffs) if np.any(np.abs(coeffs[:-1]) > 0) else np.array([])
    best = None
    for root in roots:
        if abs(root.imag) > 1e-9 * max(1.0, abs(root.real)):
            continue
        mu = float(root.real)
        if not (mu_range[0] <= mu <= mu_range[1]):
            continue
        mat = _matrix(mu, contacts, pivot_b, n, t, grav)
        normal, *_ = np.linalg.lstsq(mat[:, :3], -mat[:, 3], rcond=None)
        if np.all(normal >= -1e-9 * np.abs(grav[1])):
            if best is None or abs(mu) < abs(best[0]):
                best = (mu, normal, mat)
    if best is None:
        raise ValueError(f"no static equilibrium with non-negative normal forces for heights {heights}, "
                         f"contact angles {alphas}")
    mu, normal, mat = best
    # polish mu with Newton on det (the cubic fit is exact up to rounding)
    for _ in range(3):
        f = np.linalg.det(_matrix(mu, contacts, pivot_b, n, t, grav))
        dmu = 1e-6
        df = (np.linalg.det(_matrix(mu + dmu, contacts, pivot_b, n, t, grav)) - np.linalg.det(
            _matrix(mu - dmu, contacts, pivot_b, n, t, grav))) / (2 * dmu)
        if df != 0.0:
            mu -= f / df
    mat = _matrix(mu, contacts, pivot_b, n, t, grav)
    normal, *_ = np.linalg.lstsq(mat[:, :3], -mat[:, 3], rcond=None)
    residual = float(np.max(np.abs(mat[:, :3] @ normal + mat[:, 3])))
    return QuasiStaticResult(mu=float(mu), normal=normal, pitch=pitch, bogie_angle=bogie_angle,
                             centres=centres, contacts=contacts, residual=residual)


def step_descent_contacts(cfg: RockerBogieConfig, z: float, step_height: float):
    """Wheel heights and contact angles while backing down a step of ``step_height`` (paper Fig. 3).

    ``z``: height of the rear wheel bottoms above the lower level. While d - z <= r the rear wheel rests
    on the step corner (alpha_r = acos((z + r - d)/r)), below that against the vertical face
    (alpha_r = pi/2). Middle and front wheels stay on the upper level (z = d, alpha = 0).
    """
    r, d = cfg.wheel_radius, step_height
    if d - z <= r:
        alpha_r = math.acos(max(-1.0, min(1.0, (z + r - d) / r)))
    else:
        alpha_r = 0.5 * math.pi
    return (z, d, d), (alpha_r, 0.0, 0.0)


def step_descent_curve(cfg: RockerBogieConfig, zs, step_height: float) -> np.ndarray:
    """mu(z) of the quasi-static step descent for each z in ``zs``."""
    return np.array([solve(cfg, *step_descent_contacts(cfg, float(z), step_height)).mu for z in zs])
