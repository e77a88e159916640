"""The discovery's correction terms (rcast_jax/terramechanics/terms.py) against the independent float64
quadrature of tests/references.py, each written here from the term's documented equation."""
from __future__ import annotations

import math

import jax.numpy as jnp
import pytest

from rcast_jax.terramechanics import ModelSpec, forces_at_slip, load_soil, make_wheel, steady_state
from rcast_jax.terramechanics import terms
from tests.references import integrate, ref_integrals  # noqa: F401  (integrate: skips without scipy)

QUAD_REL = 2e-6  # the production quadrature order against adaptive quadrature (as tests/test_terramechanics.py)
R, B, H = 0.1, 0.06, 0.02


def _ref_kwargs(name, a, soil, wheel, s, h):
    """The documented equation of term ``name`` at coefficient ``a``, as arguments of ref_integrals."""
    r = float(wheel.radius)
    tf = math.acos(1 - h / r)
    c1 = float(soil.theta_m_c1)
    lam = float(wheel.grouser_count) * float(wheel.grouser_height) / (2 * math.pi * r)
    if name == "t_sigma_slip":
        return dict(sigma_factor=lambda t: math.exp(a * s))
    if name == "t_sigma_sinkage":
        return dict(sigma_factor=lambda t: math.exp(a * h / r))
    if name == "t_sigma_front":
        return dict(sigma_factor=lambda t: math.exp(a * (t - c1 * tf) / tf))
    if name == "t_front_pressure":
        gamma = float(soil.density) * float(soil.gravity)
        return dict(sigma_extra=lambda t: a * gamma * (r * math.cos(t) - (r - h)) if t > 0 else 0.0)
    if name == "t_tau_slip":
        return dict(tau_factor=math.exp(a * s))
    if name == "t_tau_lugs":
        return dict(tau_factor=math.exp(a * lam))
    if name == "t_n_slip":
        return dict(n=float(soil.n) + a * s)
    if name == "t_n_abs_slip":
        return dict(n=float(soil.n) + a * abs(s))
    if name == "t_K_slip":
        return dict(K=float(soil.shear_modulus) * math.exp(a * s))
    if name == "t_peak_slip":
        return dict(c2=a)
    raise KeyError(name)


CASES = [("lete_sand", 0, 0.0, 0.4), ("dry_sand", 12, 0.008, -0.3), ("clay", 18, 0.006, 0.7)]


@pytest.mark.parametrize("name", terms.term_names())
@pytest.mark.parametrize("soil_name,ng,hg,s", CASES)
def test_term_matches_independent_quadrature(name, soil_name, ng, hg, s):
    lim = terms.terms()[name].params[0].hi
    a = 0.3 * lim * (1 if ng != 12 else -1)  # both signs over the cases
    soil = terms.with_term_params(load_soil(soil_name)).set(**{name: jnp.asarray(a)})
    wheel = make_wheel(R, B, grouser_count=ng, grouser_height=hg)
    f = forces_at_slip(soil, wheel, H, s, spec=ModelSpec(effects=(name,)))
    fz, fx, tq = ref_integrals(soil, R, B, H, s, **_ref_kwargs(name, a, soil, wheel, s, H))
    base = forces_at_slip(soil, wheel, H, s)
    assert float(f.vertical_force) == pytest.approx(fz, rel=QUAD_REL)
    assert float(f.drawbar_pull) == pytest.approx(fx, abs=QUAD_REL * abs(fz))
    assert float(f.torque) == pytest.approx(tq, abs=QUAD_REL * abs(fz) * R)
    if name != "t_tau_lugs" or ng > 0:  # a smooth rim has lambda = 0: no change there
        assert abs(float(f.drawbar_pull) - float(base.drawbar_pull)) + abs(float(f.vertical_force) -
                                                                           float(base.vertical_force)) > 1e-3


@pytest.mark.parametrize("name", terms.term_names())
def test_every_term_vanishes_with_its_coefficient(name):
    soil = terms.with_term_params(load_soil("dry_sand"))
    wheel = make_wheel(0.1, 0.05, grouser_count=12, grouser_height=0.008)
    base = steady_state(soil, wheel, 40.0, -0.4)
    off = steady_state(soil, wheel, 40.0, -0.4, spec=ModelSpec(effects=(name,)))
    assert float(off.drawbar_pull) == pytest.approx(float(base.drawbar_pull), rel=1e-12, abs=1e-12)
    assert float(off.sinkage) == pytest.approx(float(base.sinkage), rel=1e-12)


def test_terms_are_not_named_effects():
    """Terms are building blocks of unnamed hypotheses: not in the registry of named effects or in soil files."""
    from rcast_jax.terramechanics import effect_names
    assert not set(terms.term_names()) & set(effect_names())
    assert not any(k.startswith("t_") for k in load_soil("dry_sand").effect_params)
