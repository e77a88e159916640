"""The fitting engine: weighted least squares on drawbar pull, torque and sinkage jointly.

    loss(u) = 1/2 sum_rows sum_q m_rq ((y_rq(T(u)) - y*_rq) / sigma_q)^2

with y the model (steady-state path, or the differentiable MJX testbed), y* the measurements, m the
measured-mask and sigma_q the data's noise scales. Two phases, all batched with vmap:

1. optax Adam from several starts in parallel (the start values spread around the initial soil), in
   compiled chunks; a start stops improving when its loss changes by less than ``rtol`` over a chunk;
2. Levenberg-Marquardt polish of the best start, with the residual Jacobian from forward-mode
   differentiation; converged when an accepted step changes u by < 1e-8 (relative) or the loss by
   < 1e-10 (relative).

Uncertainty (Laplace): Cov(u) = s^2 (J^T J)^-1 at the optimum, s^2 = chi^2 / (N - p) (the measured
scatter should make s^2 ~ 1; a larger value means misfit and widens the intervals honestly);
95 % intervals u +- 1.96 sd mapped through T. Bootstrap (option): the fit is repeated on B resamples
of the trials within each slip level, all B fits in one batched computation; intervals are the
2.5 / 97.5 % percentiles.
"""
from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from rcast_jax.core.smath import Z975
from rcast_jax.fitting.data import FitData
from rcast_jax.fitting.space import Space


@dataclasses.dataclass(frozen=True)
class FitSettings:
    starts: int = 8
    start_spread: float = 0.5     # std of the start offsets in u
    adam_lr: float = 0.05
    adam_chunk: int = 25
    adam_max_chunks: int = 12
    rtol: float = 1e-4            # Adam is the global phase; LM converges the chosen start
    lm_iters: int = 60
    seed: int = 0


def residuals(model, space: Space, base, data: FitData, u):
    """Scaled residuals (R*3,) at u (zero where not measured or padded)."""
    y = model(space.to_physical(u), data, base)  # (R, 3)
    w = data.mask * data.row_mask[:, None]
    return (((y - data.meas) / data.scale[None, :]) * w).reshape(-1)


def _loss(model, space, base, data, u):
    return 0.5 * jnp.sum(residuals(model, space, base, data, u) ** 2)


def _adam(settings: FitSettings):
    return optax.adam(settings.adam_lr)


@functools.partial(jax.jit, static_argnames=("model", "space", "settings"))
def _adam_init(model, space, settings, u0s):
    return jax.vmap(_adam(settings).init)(u0s)


@functools.partial(jax.jit, static_argnames=("model", "space", "settings"))
def _adam_chunk(model, space, settings, base, data, u, st):
    """``settings.adam_chunk`` Adam iterations for every start (vmapped); returns (u, state, losses)."""
    opt = _adam(settings)
    vg = jax.value_and_grad(lambda uu: _loss(model, space, base, data, uu))

    def step(carry, _):
        uu, ss = carry
        val, g = vg(uu)
        g = jnp.where(jnp.isfinite(g), g, 0.0)  # guard: a start in an unphysical corner
        upd, ss = opt.update(g, ss)
        return (optax.apply_updates(uu, upd), ss), val

    def run(uu, ss):
        (uu, ss), vals = jax.lax.scan(step, (uu, ss), None, length=settings.adam_chunk)
        return uu, ss, vals[-1]

    return jax.vmap(run)(u, st)


@functools.partial(jax.jit, static_argnames=("model", "space"))
def _losses(model, space, base, data, u):
    return jax.vmap(lambda uu: _loss(model, space, base, data, uu))(u)


def residuals_and_jacobian(res, u, free_mask=None, has_aux=False):
    """(r, J) at u in one forward-mode pass (the primal is shared by every tangent direction); columns of
    held directions (``free_mask`` 0) are zero. With ``has_aux``, ``res`` returns (r, aux): (r, J, aux)."""
    if has_aux:
        J, (r, aux) = jax.jacfwd(lambda uu: (lambda v, a: (v, (v, a)))(*res(uu)), has_aux=True)(u)
    else:
        J, r = jax.jacfwd(lambda uu: (lambda v: (v, v))(res(uu)), has_aux=True)(u)
        aux = None
    J = J if free_mask is None else J * free_mask[None, :]
    return (r, J, aux) if has_aux else (r, J)


class LMResult(NamedTuple):
    u: jnp.ndarray
    loss: jnp.ndarray
    converged: jnp.ndarray
    iterations: jnp.ndarray
    residuals: jnp.ndarray  # r at u
    jacobian: jnp.ndarray   # J at u (held columns zero)
    aux: object = None      # what ``res`` returned beside r at u (``has_aux``)


def levenberg_marquardt(res, u0, iters, lam0: float = 1e-3, free_mask=None, has_aux: bool = False,
                        ftol=1e-10) -> LMResult:
    """LM with at most ``iters`` iterations (vmappable; ``iters`` may be traced): returns u, the loss, the
    converged flag, the iterations used, and the residuals and Jacobian at u (for the covariance).

    ``free_mask`` (p,) of 0/1: directions with 0 are held (identity rows in the normal equations). Each
    iteration costs one forward-mode pass: the residuals and Jacobian at the accepted point are carried,
    so a trial point's (r, J) is computed once and kept if the step is accepted. The loop ends when every
    fit (under vmap: every lane) has converged, or after ``iters`` iterations. The model is traced once: the
    loop's first pass evaluates u0 (a model with many effects takes seconds to trace; a separate evaluation
    before the loop would double that, and the compiled program). ``has_aux``: ``res`` returns (r, aux),
    the aux at u is returned too (e.g. predictions on rows the residuals mask out). Converged: an accepted
    step with |step| <= 1e-8 (1 + |u|) or a loss change <= ``ftol`` (1 + loss) (may be traced).
    """
    mask = jnp.ones_like(u0) if free_mask is None else free_mask
    res_aux = res if has_aux else (lambda uu: (res(uu), None))
    r_shape, aux_shape = jax.eval_shape(res_aux, u0)
    zero = lambda x: jnp.zeros(x.shape, x.dtype)  # noqa: E731
    zeros = (zero(r_shape), jnp.zeros(r_shape.shape + u0.shape, u0.dtype), jax.tree_util.tree_map(zero, aux_shape))

    def cond(carry):
        k, done = carry[0], carry[5]
        return (k <= iters) & ~done

    def body(carry):
        k, u, r, J, lam, done, used, aux = carry
        first = k == 0  # the first pass only evaluates u0
        f = 0.5 * jnp.sum(r ** 2)
        A = J.T @ J
        g = J.T @ r
        A = A + jnp.diag(1.0 - mask)
        step = -jnp.linalg.solve(A + lam * jnp.diag(jnp.diag(A) + 1e-12), g) * mask
        step = jnp.where(first, 0.0, step)
        u_new = u + step
        r_new, J_new, aux_new = residuals_and_jacobian(res_aux, u_new, mask, has_aux=True)
        f_new = 0.5 * jnp.sum(r_new ** 2)
        better = jnp.isfinite(f_new) & (f_new < f) & jnp.all(jnp.isfinite(J_new))
        small = (jnp.linalg.norm(step) <= 1e-8 * (1.0 + jnp.linalg.norm(u))) | (
            jnp.abs(f - f_new) <= ftol * (1.0 + f))
        take = first | (better & ~done)
        pick = lambda a, b: jnp.where(take, a, b)  # noqa: E731
        u, r, J = pick(u_new, u), pick(r_new, r), pick(J_new, J)
        aux = jax.tree_util.tree_map(pick, aux_new, aux)
        lam = jnp.where(first, lam, jnp.where(better, lam * 0.3, lam * 10.0))
        used = used + jnp.where(done | first, 0, 1)
        done = ~first & (done | (better & small) | (lam > 1e10))
        return k + 1, u, r, J, lam, done, used, aux

    r0, J0, aux0 = zeros
    carry = (jnp.asarray(0), u0, r0, J0, jnp.asarray(lam0, dtype=u0.dtype), jnp.asarray(False), jnp.asarray(0), aux0)
    _, u, r, J, lam, done, used, aux = jax.lax.while_loop(cond, body, carry)
    return LMResult(u, 0.5 * jnp.sum(r ** 2), done, used, r, J, aux)


def laplace(r, J, n_obs, p):
    """Laplace covariance from the residuals r and Jacobian J at the optimum."""
    chi2 = jnp.sum(r ** 2)
    dof = jnp.maximum(n_obs - p, 1)
    s2 = chi2 / dof
    A = J.T @ J
    cov = s2 * jnp.linalg.pinv(A, rtol=1e-12)
    return cov, s2, chi2, A


@functools.partial(jax.jit, static_argnames=("model", "space", "iters"))
def _polish(model, space, iters, base, data, u0):
    res = lambda uu: residuals(model, space, base, data, uu)  # noqa: E731
    lm = levenberg_marquardt(res, u0, iters)
    n_obs = jnp.sum(data.mask * data.row_mask[:, None])
    cov, s2, chi2, A = laplace(lm.residuals, lm.jacobian, n_obs, len(space.names))
    return lm.u, lm.loss, lm.converged, lm.iterations, cov, s2, chi2, A


@dataclasses.dataclass
class FitOutcome:
    u: np.ndarray
    loss: float
    cov: np.ndarray
    s2: float
    chi2: float
    fisher: np.ndarray
    lm_converged: bool
    lm_iterations: int
    adam_history: list
    start_losses: np.ndarray


def start_points(space: Space, u_init, settings: FitSettings):
    rng = np.random.default_rng(settings.seed)
    offsets = rng.standard_normal((settings.starts, len(space.names))) * settings.start_spread
    offsets[0] = 0.0  # the initial soil itself is always one start
    return jnp.asarray(np.asarray(u_init)[None, :] + offsets)


def fit(model, space: Space, base, data: FitData, u_init, settings: FitSettings = FitSettings(),
        progress=None) -> FitOutcome:
    """Fit one data set: multi-start Adam (stops when no start improves by ``rtol`` over a chunk), then LM
    from the best start, with the Laplace covariance."""
    u = start_points(space, u_init, settings)
    st = _adam_init(model, space, settings, u)
    history, prev = [], None
    for k in range(settings.adam_max_chunks):
        u, st, last = _adam_chunk(model, space, settings, base, data, u, st)
        last = np.asarray(last)
        history.append(last)
        if progress is not None:
            progress(k + 1, settings.adam_max_chunks)
        if prev is not None and np.all(np.abs(prev - last) <= settings.rtol * np.maximum(np.abs(last), 1e-12)):
            break
        prev = last
    if progress is not None:
        progress(settings.adam_max_chunks, settings.adam_max_chunks)
    losses = np.asarray(_losses(model, space, base, data, u))
    best = int(np.nanargmin(np.where(np.isfinite(losses), losses, np.inf)))
    ub, f, done, used, cov, s2, chi2, A = _polish(model, space, settings.lm_iters, base, data, u[best])
    return FitOutcome(u=np.asarray(ub), loss=float(f), cov=np.asarray(cov), s2=float(s2), chi2=float(chi2),
                      fisher=np.asarray(A), lm_converged=bool(done), lm_iterations=int(used), adam_history=history,
                      start_losses=losses)


@functools.partial(jax.jit, static_argnames=("model", "space", "settings"))
def _fit_many(model, space, settings, base, batch, u0s):
    opt = _adam(settings)
    n_adam = settings.adam_chunk * settings.adam_max_chunks

    def one(data):
        res = lambda uu: residuals(model, space, base, data, uu)  # noqa: E731
        vg = jax.value_and_grad(lambda uu: 0.5 * jnp.sum(res(uu) ** 2))

        def step(carry, _):
            uu, ss = carry
            val, g = vg(uu)
            g = jnp.where(jnp.isfinite(g), g, 0.0)
            upd, ss = opt.update(g, ss)
            return (optax.apply_updates(uu, upd), ss), val

        def run_start(u0):
            (uu, _), _ = jax.lax.scan(step, (u0, opt.init(u0)), None, length=n_adam)
            return uu, 0.5 * jnp.sum(res(uu) ** 2)

        us, ls = jax.vmap(run_start)(u0s)
        ls = jnp.where(jnp.isfinite(ls), ls, jnp.inf)
        lm = levenberg_marquardt(res, us[jnp.argmin(ls)], settings.lm_iters)
        n_obs = jnp.sum(data.mask * data.row_mask[:, None])
        cov, s2, _, _ = laplace(lm.residuals, lm.jacobian, n_obs, len(space.names))
        return lm.u, lm.loss, cov, s2, lm.converged

    return jax.vmap(one)(batch)


def fit_many(model, space: Space, base, batch: FitData, u_init, settings: FitSettings = FitSettings()):
    """Fit B data sets at once: one compiled, vmapped computation with fixed iteration counts
    (``adam_chunk * adam_max_chunks`` Adam steps per start, then ``lm_iters`` LM steps).

    ``batch``: FitData with a leading axis B (pad rows with :func:`rcast_jax.fitting.data.pad`).
    Returns numpy (u (B, p), loss (B,), cov (B, p, p), s2 (B,), lm_converged (B,)).
    """
    out = _fit_many(model, space, settings, base, batch, start_points(space, u_init, settings))
    return tuple(np.asarray(o) for o in out)


def intervals_from_cov(space: Space, u: np.ndarray, cov: np.ndarray, z: float = Z975):
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    lo = space.to_physical(jnp.asarray(u - z * sd))
    hi = space.to_physical(jnp.asarray(u + z * sd))
    return {n: [float(min(lo[n], hi[n])), float(max(lo[n], hi[n]))] for n in space.names}, sd


def correlation(cov: np.ndarray) -> np.ndarray:
    sd = np.sqrt(np.clip(np.diag(cov), 1e-300, None))
    c = cov / np.outer(sd, sd)
    return np.clip(c, -1.0, 1.0)
