"""Free parameters mapped to their physical ranges: x = T(u), u unconstrained and O(1).

* ``log``:      x = ref exp(u)                       (x > 0; moduli, shear modulus, density)
* ``softplus``: x = ref softplus(u)                  (x >= 0, may be ~0; cohesion, k_c)
* ``logit``:    x = lo + (hi - lo) sigmoid(u)        (bounded; n, friction angle, angle ratios, effects)
* ``loglogit``: x = lo (hi/lo)^sigmoid(u)            (bounded, spanning decades; the shear modulus K)

K is bounded to [0.1 mm, 0.5 m]: the smallest published value in the reference tables is 0.6 mm (Agarwal
et al. 2019), the largest 0.2 m (RoSE, as coded). Without the lower limit a fit to data that the model
cannot follow can drive K to ~1e-9 m, where the shear stress jumps where the shear displacement changes
sign (skid) and no quadrature of the contact arc resolves it (the discovery's numerics check caught this).

A parameter's 95 % interval is computed in u (where the Laplace approximation is better behaved) and
mapped through T, so intervals respect positivity and bounds.
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from rcast_jax.core.errors import ConfigError
from rcast_jax.terramechanics import effects as effects_lib


@dataclasses.dataclass(frozen=True)
class Transform:
    kind: str
    ref: float = 1.0
    lo: float = 0.0
    hi: float = 1.0

    def forward(self, u):
        if self.kind == "log":
            return self.ref * jnp.exp(u)
        if self.kind == "softplus":
            return self.ref * jax.nn.softplus(u)
        if self.kind == "loglogit":
            return self.lo * jnp.exp(jnp.log(self.hi / self.lo) * jax.nn.sigmoid(u))
        return self.lo + (self.hi - self.lo) * jax.nn.sigmoid(u)

    def inverse(self, x: float) -> float:
        x = float(x)
        if self.kind == "log":
            return float(np.log(max(x, 1e-12 * self.ref) / self.ref))
        if self.kind == "softplus":
            y = max(x / self.ref, 1e-3)  # start away from the flat tail of softplus
            return float(y + np.log(-np.expm1(-y)))
        if self.kind == "loglogit":
            f = np.log(max(x, self.lo) / self.lo) / np.log(self.hi / self.lo)
        else:
            f = (x - self.lo) / (self.hi - self.lo)
        f = min(max(f, 1e-4), 1 - 1e-4)
        return float(np.log(f / (1 - f)))

    def at_bound(self, u: float) -> bool:
        """The optimum sits on a range limit (the map is flat there: no curvature, no interval)."""
        if self.kind == "log":
            return abs(u) > 30.0
        if self.kind == "softplus":
            return u < -9.0            # x < 1.2e-4 ref
        return abs(u) > 9.2            # within 1e-4 of either end of (lo, hi)

    def describe(self) -> str:
        return {"log": f"x = {self.ref:g} exp(u)", "softplus": f"x = {self.ref:g} softplus(u)",
                "loglogit": f"x = {self.lo:g} ({self.hi:g}/{self.lo:g})^sigmoid(u)"}.get(
            self.kind, f"x in ({self.lo:g}, {self.hi:g}) by sigmoid")


BASE_TRANSFORMS = {
    "n": Transform("logit", lo=0.1, hi=3.0),
    "k_c": Transform("softplus", ref=1e4),
    "k_phi": Transform("log", ref=1e6),
    "cohesion": Transform("softplus", ref=1e3),
    "friction_angle_deg": Transform("logit", lo=5.0, hi=60.0),
    "shear_modulus": Transform("loglogit", lo=1e-4, hi=0.5),
    "theta_m_c1": Transform("logit", lo=0.0, hi=1.0),
    "theta_m_c2": Transform("logit", lo=0.0, hi=1.0),
    "theta_r_c3": Transform("logit", lo=0.0, hi=1.0),
    "density": Transform("log", ref=1500.0),
}


def transform_for(name: str) -> Transform:
    if name in BASE_TRANSFORMS:
        return BASE_TRANSFORMS[name]
    for e in effects_lib.all_effects().values():  # named effects and the discovery's correction terms
        for p in e.params:
            if p.name == name:
                return Transform("logit", lo=p.lo, hi=p.hi)
    known = list(BASE_TRANSFORMS) + [p.name for e in effects_lib.registry().values() for p in e.params
                                     if not p.soil_key]
    raise ConfigError("--free", name, "is not a fittable parameter", ", ".join(known))


@dataclasses.dataclass(frozen=True)
class Space:
    names: tuple[str, ...]

    def __post_init__(self):
        if len(set(self.names)) != len(self.names):
            raise ConfigError("--free", None, f"lists a parameter twice: {self.names}")
        for n in self.names:
            transform_for(n)

    @property
    def transforms(self):
        return [transform_for(n) for n in self.names]

    def to_physical(self, u) -> dict:
        return {n: t.forward(u[i]) for i, (n, t) in enumerate(zip(self.names, self.transforms))}

    def from_physical(self, values: dict) -> np.ndarray:
        return np.array([t.inverse(values[n]) for n, t in zip(self.names, self.transforms)])
