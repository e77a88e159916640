"""Small statistics helpers (F and t distributions through the regularised incomplete beta function)."""
from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
from jax.scipy.special import betainc


def f_sf(f: float, d1: float, d2: float) -> float:
    """P(F > f) for an F(d1, d2) variable."""
    if not (d1 > 0 and d2 > 0) or not np.isfinite(f):
        return float("nan")
    if f <= 0:
        return 1.0
    x = d2 / (d2 + d1 * f)
    return float(betainc(jnp.asarray(d2 / 2.0), jnp.asarray(d1 / 2.0), jnp.asarray(x)))


def t_sf(t: float, dof: float) -> float:
    """One-sided P(T > t) for Student's t with ``dof`` degrees of freedom."""
    if dof <= 0 or not np.isfinite(t):
        return float("nan")
    x = dof / (dof + t * t)
    tail = 0.5 * float(betainc(jnp.asarray(dof / 2.0), jnp.asarray(0.5), jnp.asarray(x)))
    return tail if t >= 0 else 1.0 - tail


def paired_one_sided(d: np.ndarray) -> tuple[float, float]:
    """(mean, p) of a one-sided paired t-test that mean(d) > 0."""
    d = np.asarray(d, dtype=float)
    n = len(d)
    if n < 2:
        return float(np.mean(d)) if n else float("nan"), float("nan")
    sd = float(np.std(d, ddof=1))
    mean = float(np.mean(d))
    if sd == 0.0:
        return mean, 0.0 if mean > 0 else 1.0
    return mean, t_sf(mean / (sd / math.sqrt(n)), n - 1)


def slope_test(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(slope, two-sided p) of a least-squares line y ~ a + b x."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = len(x)
    if n < 3 or np.ptp(x) == 0:
        return 0.0, float("nan")
    xm = x - x.mean()
    b = float(np.sum(xm * (y - y.mean())) / np.sum(xm * xm))
    resid = y - y.mean() - b * xm
    s2 = float(np.sum(resid ** 2) / (n - 2))
    se = math.sqrt(s2 / float(np.sum(xm * xm))) if s2 > 0 else 0.0
    if se == 0.0:
        return b, 0.0 if b != 0 else 1.0
    return b, 2.0 * t_sf(abs(b / se), n - 2)
