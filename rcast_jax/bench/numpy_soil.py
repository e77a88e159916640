"""The base wheel-soil force law in numpy, for the C MuJoCo baseline (same equations and quadrature as
:mod:`rcast_jax.terramechanics.forces`: Bekker, Wong-Reece arc, Janosi shear, graded Gauss-Legendre)."""
from __future__ import annotations

import math

import numpy as np


class NumpySoil:
    def __init__(self, soil, radius, width, order=8, damping=300.0):
        self.n = float(soil.n)
        self.k = float(soil.k_c) / width + float(soil.k_phi)
        self.c = float(soil.cohesion)
        self.tan_phi = math.tan(math.radians(float(soil.friction_angle_deg)))
        self.K = float(soil.shear_modulus)
        self.c1 = float(soil.theta_m_c1)
        self.r, self.b = radius, width
        x, w = np.polynomial.legendre.leggauss(order)
        self.t = 0.5 * (x + 1.0)
        self.wt = 0.5 * w
        self.damping = damping

    def forces(self, h, vx, omega):
        """(DP, Fz, T) for arrays of wheels (forward travel)."""
        r, n = self.r, self.n
        contact = h > 1e-9
        h = np.clip(h, 1e-9, r)
        rw = r * omega
        den = np.maximum(np.maximum(rw, vx), 1e-6)
        s = np.clip((rw - vx) / den, -1.0, 1.0)
        tf = np.arccos(1.0 - h / r)
        tm = self.c1 * tf
        tr = np.zeros_like(tf)
        # graded panels: front theta = tf + (tm - tf) t^2, rear theta = tr + (tm - tr) t^2
        t, wt = self.t[None, :], self.wt[None, :]
        thf = tf[:, None] + (tm - tf)[:, None] * t * t
        wf = np.abs(tm - tf)[:, None] * 2.0 * t * wt
        thr = tr[:, None] + (tm - tr)[:, None] * t * t
        wr = np.abs(tm - tr)[:, None] * 2.0 * t * wt
        span = np.maximum(tm - tr, 1e-12)[:, None]
        ter = tf[:, None] - (thr - tr[:, None]) * (tf - tm)[:, None] / span
        th = np.concatenate([thr, thf], 1)
        te = np.concatenate([ter, thf], 1)
        w = np.concatenate([wr, wf], 1)
        base = np.maximum(np.cos(te) - np.cos(tf)[:, None], 0.0)
        sigma = self.k * r ** n * base ** n
        kap = np.where(s >= 0, 1.0 - s, 1.0 / np.maximum(1.0 + s, 1e-2))
        j = r * ((tf[:, None] - th) - kap[:, None] * (np.sin(tf)[:, None] - np.sin(th)))
        tau = (self.c + sigma * self.tan_phi) * np.sign(j) * (-np.expm1(-np.abs(j) / self.K))
        fz = r * self.b * np.sum(w * (sigma * np.cos(th) + tau * np.sin(th)), 1)
        fx = r * self.b * np.sum(w * (tau * np.cos(th) - sigma * np.sin(th)), 1)
        tq = r * r * self.b * np.sum(w * tau, 1)
        return np.where(contact, fx, 0), np.where(contact, fz, 0), np.where(contact, tq, 0)
