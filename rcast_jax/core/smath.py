"""Autodiff-safe numerics (house rule, after jaxsim ``rbda/contacts/soft.py``).

Every epsilon carries a one-line reason.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

# The 97.5 % quantile of the standard normal distribution (two-sided 95 % intervals), to 16 digits.
Z975 = 1.959963984540054

# Below this squared norm a vector is treated as zero; keeps sqrt's gradient finite at 0.
_NORM_EPS2 = 1e-24


def safe_norm(x, axis=-1, keepdims=False):
    """Euclidean norm with a finite (zero) gradient at x = 0."""
    sq = jnp.sum(x * x, axis=axis, keepdims=keepdims)
    ok = sq > _NORM_EPS2
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, sq, 1.0)), 0.0)


def safe_pow(base, exponent):
    """max(base, 0) ** exponent with finite value and gradient for base <= 0 (double-where).

    Needed for Bekker stresses ``(cos th - cos th_f)^n`` with non-integer n, where the base dips
    below zero at the arc ends (reference section 14, "NaN from pow of a negative base").
    """
    pos = base > 0.0
    safe_base = jnp.where(pos, base, 1.0)
    return jnp.where(pos, safe_base ** exponent, 0.0)


def cross(a, b):
    """3-vector cross product on the last axis (explicit, fuses well in XLA)."""
    return jnp.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def xp_of(*xs):
    """numpy for plain numpy/float inputs (exact float64 MJCF writing), jax.numpy if any is a jax array."""
    return jnp if any(isinstance(x, jax.Array) for x in xs) else np


def bisect(f, lo, hi, steps: int):
    """Bracket of a sign change of ``f`` (negative at ``lo``, non-negative at ``hi``) after ``steps`` halvings
    (static count, jit- and vmap-friendly). Returns (lo, hi)."""
    def body(_, bracket):
        a, b = bracket
        mid = 0.5 * (a + b)
        below = f(mid) < 0.0
        return jnp.where(below, mid, a), jnp.where(below, b, mid)
    return jax.lax.fori_loop(0, steps, body, (lo, hi))
