"""Steady-state evaluation path: sinkage from the vertical load balance Fz(h) = W, then the forces.

The solve works in x = log h, where Fz (close to a power of h) is nearly linear: a fixed-count bisection
of the monotone Fz over [log(h_min), log(h_max)] followed by a few Newton steps kept inside the final
bracket (static iteration counts: jit- and vmap-friendly); derivatives use implicit differentiation,
dh/dp = -(dFz/dp)/(dFz/dh), through ``jax.lax.custom_root``, never through the loop (reference section 5).
Against a 60-bisection + 12-Newton reference in h over random wheels, loads 5-150 N, slips -0.95 ... 0.95,
three soils and effect sets, 6 + 4 steps gave at most 8e-14 relative error, 5 + 4 gave 7e-9 (16 + 4 steps in
h, the earlier solver, 3e-14 at ~1.7x the cost).
"""
from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from rcast_jax.core.smath import bisect
from rcast_jax.terramechanics.forces import ModelSpec, SoilForces, excavation_depth, forces_at_slip
from rcast_jax.terramechanics.params import Soil, Wheel

BISECTION_STEPS = 7   # brackets log h to log(h_max / h_min) / 2^7 = 0.13 (h within +-6 %) ...
NEWTON_STEPS = 4      # ... from which Newton converges quadratically to float64 resolution
H_MIN_RATIO = 1e-7    # h_min = 1e-7 r: the solve returns at least this (~1e-8 m; a load that needs less is ~0)


def solve_sinkage(soil: Soil, wheel: Wheel, load, slip, tan_beta=0.0, spec: ModelSpec = ModelSpec(),
                  h_max_ratio: float = 0.999):
    """Sinkage h [m] with Fz(h) = load [N] at the given slip (h_max = h_max_ratio * r if unsupported).

    h counts from the undisturbed surface; where an effect digs a trench of depth dz (lug_excavation) the soil
    is compacted by h - dz, and the solve works in log(h - dz) (Fz = 0 above the trench floor)."""
    r = wheel.radius
    dz = jax.lax.stop_gradient(excavation_depth(soil, wheel, slip, spec))  # only moves the bracket

    def residual(h):
        return forces_at_slip(soil, wheel, h, slip, tan_beta, spec).vertical_force - load

    def solve(f, h0):
        del h0
        g = lambda x: f(dz + jnp.exp(x))  # noqa: E731  (x = log of the compaction sinkage h - dz)
        lo, hi = bisect(g, jnp.log(H_MIN_RATIO * r), jnp.log(h_max_ratio * r), BISECTION_STEPS)

        def newton(_, x):
            val, slope = jax.jvp(g, (x,), (jnp.ones_like(x),))
            step = val / jnp.where(slope > 0.0, slope, 1.0)
            return jnp.clip(x - step, lo, hi)  # stay in the bracket: Fz is monotone there

        return dz + jnp.exp(jax.lax.fori_loop(0, NEWTON_STEPS, newton, 0.5 * (lo + hi)))

    def tangent_solve(g, y):
        return y / g(jnp.ones_like(y))

    return jax.lax.custom_root(residual, 0.5 * r, solve, tangent_solve)


def steady_state(soil: Soil, wheel: Wheel, load, slip, tan_beta=0.0, spec: ModelSpec = ModelSpec()) -> SoilForces:
    """Steady-state forces of a wheel under ``load`` [N] at slip ``s`` (forward travel).

    Derivatives: F(h*(p), p) with Fz(h*, p) = W, so dF = dF/dp dp + dF/dh dh, dh = (dW - dFz/dp dp) / (dFz/dh)
    (implicit function theorem). The rule below evaluates dF/dp dp for all outputs in one forward-mode pass and
    dF/dh in one more, i.e. K + 1 force evaluations for K tangent directions (jacfwd); differentiating the
    sinkage solve and the forces separately would take 2 K + 1."""
    return _steady(spec, soil, wheel, load, slip, tan_beta)


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def _steady(spec, soil, wheel, load, slip, tan_beta):
    h = solve_sinkage(soil, wheel, load, slip, tan_beta, spec)
    return forces_at_slip(soil, wheel, h, slip, tan_beta, spec)


@_steady.defjvp
def _steady_jvp(spec, primals, tangents):
    soil, wheel, load, slip, tan_beta = primals
    d_soil, d_wheel, d_load, d_slip, d_tan = tangents
    h = solve_sinkage(soil, wheel, load, slip, tan_beta, spec)  # differentiable (custom_root): higher orders too
    out, d_p = jax.jvp(lambda so, wh, sl, tb: forces_at_slip(so, wh, h, sl, tb, spec),
                       (soil, wheel, slip, tan_beta), (d_soil, d_wheel, d_slip, d_tan))
    _, d_h = jax.jvp(lambda hh: forces_at_slip(soil, wheel, hh, slip, tan_beta, spec), (h,), (jnp.ones_like(h),))
    slope = d_h.vertical_force
    dh = (d_load - d_p.vertical_force) / jnp.where(slope > 0.0, slope, 1.0)
    return out, jax.tree_util.tree_map(lambda a, b: a + b * dh, d_p, d_h)
