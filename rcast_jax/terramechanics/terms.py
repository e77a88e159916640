"""Correction terms: the building blocks of the discovery's unnamed hypotheses ("proposals").

When no named effect of the registry (:mod:`rcast_jax.terramechanics.effects`) explains a misfit, the
discovery proposes a sparse combination of these generic terms at the stress level instead, fitted jointly
with the soil. Each term is an :class:`~rcast_jax.terramechanics.effects.Effect` with one signed,
dimensionless coefficient ``a`` (range symmetric about 0) that changes one ingredient of the base model as a
function of one covariate: the normal or shear stress over the contact arc, the sinkage exponent, the shear
modulus or the stress-peak angle, against slip s (negative in skid), relative sinkage h/r, the lug density
lambda = N_g h_g / (2 pi r) or the position on the arc. Every term is exactly the base model at a = 0
(multiplicative terms are exponentials: the stress stays positive for every a).

They are *not* named effects: they have no physical source of their own and are not in the registry, the soil
files or ``--effects`` lists of the CLI; a fitted combination is reported as a hypothesis with its formula,
held-out gain and the named effect it most resembles (:mod:`rcast_jax.discovery.workflow`).
"""
from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from rcast_jax.terramechanics.effects import Effect, EffectParam


def _coef(name, lim, doc):
    return (EffectParam(name, 0.0, -lim, lim, "-", doc),)


def lug_density(wheel):
    """lambda = N_g h_g / (2 pi r): lug face height per unit rim length (0 for a smooth rim)."""
    return wheel.grouser_count * wheel.grouser_height / (2.0 * jnp.pi * wheel.radius)


def _one(x):
    return jnp.ones_like(x)


# stress_scale(theta, theta_f, theta_m, s, h, wheel, p) -> (factor on sigma, factor on tau_max)
def _sigma_slip(theta, theta_f, theta_m, s, h, wheel, p):
    return jnp.exp(p["t_sigma_slip"] * s) * _one(theta), _one(theta)


def _sigma_sinkage(theta, theta_f, theta_m, s, h, wheel, p):
    return jnp.exp(p["t_sigma_sinkage"] * h / wheel.radius) * _one(theta), _one(theta)


def _sigma_front(theta, theta_f, theta_m, s, h, wheel, p):
    return jnp.exp(p["t_sigma_front"] * (theta - theta_m) / jnp.maximum(theta_f, 1e-9)), _one(theta)


def _tau_slip(theta, theta_f, theta_m, s, h, wheel, p):
    return _one(theta), jnp.exp(p["t_tau_slip"] * s) * _one(theta)


def _tau_lugs(theta, theta_f, theta_m, s, h, wheel, p):
    return _one(theta), jnp.exp(p["t_tau_lugs"] * lug_density(wheel)) * _one(theta)


def _front_pressure(ctx, p):
    """Closed form of the extra normal stress a rho g z(theta) on the front arc, z = r cos(theta) - (r - h)."""
    r, b, th = ctx.radius, ctx.width, ctx.theta_f
    d = r - ctx.sinkage
    k = p["t_front_pressure"] * ctx.unit_weight * b * r
    dfx = -k * (0.5 * r * jnp.sin(th) ** 2 - d * (1.0 - jnp.cos(th)))
    dfz = k * (r * (0.5 * th + 0.25 * jnp.sin(2.0 * th)) - d * jnp.sin(th))
    z = jnp.zeros_like(dfx)
    return dfx, dfz, z, z


TERMS = (
    Effect(name="t_sigma_slip", summary="normal stress scaled with slip",
           equation="sigma -> sigma exp(a s)", source="correction term", params=_coef("t_sigma_slip", 3.0, "a"),
           stress_scale=_sigma_slip),
    Effect(name="t_sigma_sinkage", summary="normal stress scaled with relative sinkage",
           equation="sigma -> sigma exp(a h / r)", source="correction term",
           params=_coef("t_sigma_sinkage", 10.0, "a"), stress_scale=_sigma_sinkage),
    Effect(name="t_sigma_front", summary="normal stress moved between the front and the rear of the arc",
           equation="sigma -> sigma exp(a (theta - theta_m) / theta_f)", source="correction term",
           params=_coef("t_sigma_front", 3.0, "a"), stress_scale=_sigma_front),
    Effect(name="t_front_pressure", summary="extra normal stress on the front arc growing with depth",
           equation="sigma -> sigma + a rho g (r cos theta - (r - h)) for theta in (0, theta_f), in the normal "
                    "terms only (not in the shear strength): Fx -= a rho g b r (r sin^2 theta_f / 2 - (r - h)(1 - "
                    "cos theta_f)), Fz += a rho g b r (r (theta_f / 2 + sin 2 theta_f / 4) - (r - h) sin theta_f)",
           source="correction term", params=_coef("t_front_pressure", 30.0, "a"), forces=_front_pressure),
    Effect(name="t_tau_slip", summary="shear strength scaled with slip",
           equation="tau_max -> tau_max exp(a s)", source="correction term", params=_coef("t_tau_slip", 3.0, "a"),
           stress_scale=_tau_slip),
    Effect(name="t_tau_lugs", summary="shear strength scaled with the lug density",
           equation="tau_max -> tau_max exp(a lambda), lambda = N_g h_g / (2 pi r)", source="correction term",
           params=_coef("t_tau_lugs", 10.0, "a"), stress_scale=_tau_lugs),
    Effect(name="t_n_slip", summary="sinkage exponent changing with slip",
           equation="n -> n + a s", source="correction term", params=_coef("t_n_slip", 2.0, "a"),
           sinkage_exponent=lambda n, geo, p: n + p["t_n_slip"] * geo.slip),
    Effect(name="t_n_abs_slip", summary="sinkage exponent changing with |slip| (drive and skid alike)",
           equation="n -> n + a |s|", source="correction term", params=_coef("t_n_abs_slip", 2.0, "a"),
           sinkage_exponent=lambda n, geo, p: n + p["t_n_abs_slip"] * jnp.abs(geo.slip)),
    Effect(name="t_K_slip", summary="shear modulus scaled with slip",
           equation="K -> K exp(a s)", source="correction term", params=_coef("t_K_slip", 5.0, "a"),
           shear_modulus=lambda k, s, p: k * jnp.exp(p["t_K_slip"] * s)),
    Effect(name="t_peak_slip", summary="stress-peak angle moving with slip",
           equation="theta_m -> theta_m + a s theta_f (clipped to [theta_r, theta_f])", source="correction term",
           params=_coef("t_peak_slip", 1.0, "a"),
           arc=lambda tf, tm, tr, s, p: (tm + p["t_peak_slip"] * s * tf, tr)),
)

_TERMS = {t.name: t for t in TERMS}


def terms() -> dict[str, Effect]:
    return dict(_TERMS)


def term_names() -> tuple[str, ...]:
    return tuple(_TERMS)


def with_term_params(soil):
    """``soil`` with every term's coefficient present in its effect parameters (0: the base model), so that
    ``soil.set(t_...=a)`` works; the soil files never hold them."""
    zero = {p.name: jnp.zeros_like(jnp.asarray(soil.n)) for t in TERMS for p in t.params}
    return dataclasses.replace(soil, effect_params={**zero, **soil.effect_params})


def without_term_params(soil):
    """``soil`` without the terms' coefficients (a soil file never holds them)."""
    return dataclasses.replace(soil, effect_params={k: v for k, v in soil.effect_params.items() if k not in
                                                    {p.name for t in TERMS for p in t.params}})
