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


PAIRED_TESTS = ("signed_rank", "t")


def paired_one_sided(d: np.ndarray, method: str = "signed_rank") -> tuple[float, float]:
    """(mean, p) of a one-sided paired test that the differences ``d`` tend to be positive.

    ``method``: 'signed_rank' (Wilcoxon's signed-rank test, exact, :func:`signed_rank_one_sided`) or 't' (Student's
    paired t test that mean(d) > 0)."""
    if method == "signed_rank":
        return signed_rank_one_sided(d)
    if method != "t":
        raise ValueError(f"paired test must be one of {', '.join(PAIRED_TESTS)}, not {method!r}")
    return paired_t_one_sided(d)


def signed_rank_one_sided(d: np.ndarray) -> tuple[float, float]:
    """(mean, p) of Wilcoxon's one-sided signed-rank test that the differences ``d`` lean positive.

    Exact and conditional on the observed ranks: zero differences are dropped (Wilcoxon), tied |d| share their
    average rank, and under the null every rank carries either sign with probability 1/2, so the p value is
    P(T+ >= t+) over the 2^n sign patterns, counted by dynamic programming over the (doubled, integer) ranks.
    Unlike the t test it does not let a few large differences swamp the others: a held-out gain confined to a
    few slip levels (an effect that acts only at high slip, or on one wheel) scores by how consistently the
    levels improve, not by the spread of the improvement's size."""
    d = np.asarray(d, dtype=float)
    mean = float(np.mean(d)) if len(d) else float("nan")
    d = d[np.isfinite(d)]
    scale = float(np.max(np.abs(d))) if len(d) else 0.0
    d = d[np.abs(d) > 1e-12 * scale] if scale > 0 else d[:0]  # exact (or round-off) zeros carry no sign
    n = len(d)
    if n == 0:
        return mean, 1.0
    a = np.abs(d)
    order = np.argsort(a, kind="stable")
    ranks2 = np.empty(n, dtype=np.int64)  # doubled average ranks (integers)
    i = 0
    while i < n:
        j = i
        while j + 1 < n and a[order[j + 1]] == a[order[i]]:
            j += 1
        ranks2[order[i:j + 1]] = i + j + 2  # 2 x mean of the ranks i + 1 ... j + 1
        i = j + 1
    t_obs = int(np.sum(ranks2[d > 0]))
    dist = np.zeros(int(np.sum(ranks2)) + 1)
    dist[0] = 1.0
    for r in ranks2:  # each rank in T+ or not, with probability 1/2 each
        shifted = np.zeros_like(dist)
        shifted[r:] = dist[:-r]
        dist = 0.5 * (dist + shifted)
    return mean, float(min(1.0, np.sum(dist[t_obs:])))


def paired_t_one_sided(d: np.ndarray) -> tuple[float, float]:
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
