"""Bekker plate pressure-sinkage law and the rigid-wheel closed forms (reference section 2).

    p(z) = (k_c / b + k_phi) z^n,     z(p) = (p / (k_c / b + k_phi))^(1/n)

b is the smaller plate dimension [m], z the sinkage [m], p the pressure [Pa].
"""
from __future__ import annotations

import jax.numpy as jnp

from rcast_jax.core.smath import safe_pow


def plate_pressure(soil, width, sinkage):
    """Pressure [Pa] under a plate of width ``width`` [m] at ``sinkage`` [m]."""
    return (soil.k_c / width + soil.k_phi) * safe_pow(sinkage, soil.n)


def plate_sinkage(soil, width, pressure):
    """Sinkage [m] of a plate of width ``width`` under ``pressure`` [Pa] (inverse of plate_pressure)."""
    return safe_pow(pressure / (soil.k_c / width + soil.k_phi), 1.0 / soil.n)


def rigid_wheel_static_sinkage(soil, radius, width, load):
    """Bekker's closed-form static sinkage of a rigid wheel (small-angle approximation, textbook form):
    z0 = [3 W / ((3 - n)(k_c + b k_phi) sqrt(D))]^(2/(2n+1)),  D = 2 r."""
    n = soil.n
    k = soil.k_c + width * soil.k_phi
    return (3.0 * load / ((3.0 - n) * k * jnp.sqrt(2.0 * radius))) ** (2.0 / (2.0 * n + 1.0))
