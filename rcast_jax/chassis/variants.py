"""Chassis variants built from parameter arrays: one row of a (variants x parameters) array -> the family's
parameters, tread, gravity, flat-ground pose, total mass and a validity code, all in JAX (jit / vmap / grad).

A :class:`VariantSpace` names the swept fields of a base config (``wheel_radius``, ``rear_wheel.x``, ...).
The per-variant path (:meth:`VariantSpace.config`: a validated config object per row) stays for single
runs, the GUI and the report's top designs; the array path is what sweeps and the optimiser run, with no
Python loop over variants. ``tests/test_variants.py`` pins the two together (fields, pose, validity codes and
a rollout equal to 1e-12 in float64).

Validity: every family check of ``validate`` is a boolean mask here; the code of a row is 1 + the index of
the first failing check in the family's ``reasons`` (0: valid), as ``validate`` raises on the first failure.
An invalid row is replaced by the base config's values before anything is simulated (:meth:`sanitize`), so
it never produces NaN or poisons its batch; its metrics are masked afterwards.
"""
from __future__ import annotations

import dataclasses
import functools

import jax.numpy as jnp
import numpy as np

from rcast_jax.chassis import families
from rcast_jax.core.errors import ConfigError

# Config fields outside the family parameters that a sweep may vary: (lower bound, inclusive, upper bound).
EXTRA = {"grousers": (0.0, True, 200.0), "grouser_height": (0.0, True, None), "gravity": (0.0, False, None)}
_COMPONENTS = {2: ("x", "z"), 3: ("x", "y", "z")}


@dataclasses.dataclass(frozen=True)
class Setter:
    """Where a sweep parameter goes: config ``field``, vector component ``comp`` (None: scalar)."""

    name: str
    field: str
    comp: int | None
    integer: bool
    lower: tuple | None  # (bound, inclusive) or None
    upper: float | None


def sweepable(cfg) -> tuple[str, ...]:
    """Parameter names a sweep of ``cfg``'s family may vary (vector fields by component)."""
    fam = families.family(cfg.family)
    out = []
    for f in list(fam.sweepable) + list(EXTRA):
        v = getattr(cfg, f)
        out += [f"{f}.{c}" for c in _COMPONENTS[len(v)]] if isinstance(v, tuple) else [f]
    return tuple(out)


def setter(cfg, name: str, source: str = "<sweep>") -> Setter:
    """The :class:`Setter` of a sweep parameter name, checked against the family (errors name the key)."""
    fam = families.family(cfg.family)
    field, _, comp = name.partition(".")
    if field not in fam.sweepable and field not in EXTRA:
        raise ConfigError(source, f"parameters.{name}", f"is not a sweepable parameter of chassis '{cfg.name}' "
                          f"(family {cfg.family})", ", ".join(sweepable(cfg)))
    val = getattr(cfg, field)
    lo = fam.sweepable.get(field) if field in fam.sweepable else EXTRA[field][:2]
    hi = EXTRA[field][2] if field in EXTRA else None
    if isinstance(val, tuple):
        comps = _COMPONENTS[len(val)]
        if comp not in comps:
            raise ConfigError(source, f"parameters.{name}", f"needs a component of the {len(val)}-vector '{field}'",
                              ", ".join(f"{field}.{c}" for c in comps))
        return Setter(name, field, comps.index(comp), False, lo, hi)
    if comp:
        raise ConfigError(source, f"parameters.{name}", f"'{field}' is a scalar and has no component '{comp}'", field)
    return Setter(name, field, None, isinstance(val, int) and not isinstance(val, bool), lo, hi)


def check_range(s: Setter, lo: float, hi: float, source: str) -> None:
    """A sweep range must stay inside the field's allowed values (named in the error)."""
    bad = []
    if s.lower is not None:
        b, inclusive = s.lower
        if lo < b or (lo == b and not inclusive):
            bad.append((">=" if inclusive else ">") + f" {b:g}")
    if s.upper is not None and hi > s.upper:
        bad.append(f"<= {s.upper:g}")
    if bad:
        raise ConfigError(source, f"parameters.{s.name}", f"= [{lo:g}, {hi:g}] leaves the allowed values",
                          " and ".join(bad))


@dataclasses.dataclass(frozen=True)
class VariantSpace:
    """The swept fields ``names`` of a base config ``base`` (hashable: a static argument of jitted code).

    ``relax_integers``: integer fields (the grouser count) take the row's value unrounded, a continuous
    relaxation for the optimiser's gradients (the force model reads the count as a real number); designs
    are rounded and re-evaluated before they are reported."""

    base: object
    names: tuple[str, ...] = ()
    relax_integers: bool = False

    @functools.cached_property
    def setters(self) -> tuple[Setter, ...]:
        return tuple(setter(self.base, n) for n in self.names)

    @functools.cached_property
    def family(self):
        return families.family(self.base.family)

    @property
    def reasons(self) -> tuple[str, ...]:
        """Reason text of each validity code (index 0: valid)."""
        return ("",) + tuple(f"key '{k}' {p}" for k, p in self.family.reasons)

    def base_row(self) -> np.ndarray:
        """The base config's values of the swept fields (float64)."""
        out = []
        for s in self.setters:
            v = getattr(self.base, s.field)
            out.append(float(v[s.comp] if s.comp is not None else v))
        return np.asarray(out, dtype=float)

    # ------------------------------------------------------------------ one row (vmap over rows for a batch)
    def _value(self, row, s: Setter, i: int):
        v = row[i]
        return jnp.round(v) if s.integer and not self.relax_integers else v

    def params(self, row):
        """Family parameters (pytree of arrays) of one row."""
        p = self.base.params()
        for i, s in enumerate(self.setters):
            if s.field in EXTRA:
                continue
            v = self._value(row, s, i)
            cur = getattr(p, s.field)
            p = p.replace(**{s.field: cur.at[s.comp].set(v) if s.comp is not None else v.astype(cur.dtype)})
        return p

    def extra(self, row, field: str):
        """grousers, grouser_height or gravity of one row (the base value when not swept)."""
        for i, s in enumerate(self.setters):
            if s.field == field:
                return self._value(row, s, i)
        dtype = jnp.asarray(0.0).dtype
        return jnp.asarray(float(getattr(self.base, field)), dtype=dtype)

    def reason_code(self, row):
        """Validity code of one row: 0 valid, else 1 + index of the first failing check."""
        bad = self.family.array_checks(self.base, self.params(row), self.extra(row, "grouser_height"))
        code = jnp.zeros((), jnp.int32)
        for k in range(len(bad) - 1, -1, -1):  # the first failing check wins (as validate raises on it)
            code = jnp.where(bad[k], k + 1, code)
        return code

    def sanitize(self, row, code):
        """The row itself if valid, else the base config's values (so invalid rows simulate something sane)."""
        base = jnp.asarray(self.base_row(), dtype=row.dtype)
        return jnp.where(code == 0, row, base)

    def flat_qpos(self, row, layout, ground_z=0.0, rear_x=0.0, depth=0.0):
        return self.family.flat_qpos_xp(self.base, self.params(row), layout, ground_z, rear_x, depth)

    def wheelbase(self, row):
        return self.family.wheelbase_xp(self.base, self.params(row))

    def total_mass(self, row):
        return self.family.total_mass_xp(self.base, self.params(row))

    # ------------------------------------------------------------------ the per-variant path
    def config(self, row):
        """Validated config object of one row (host floats; raises ConfigError for impossible geometry)."""
        changes: dict = {}
        for s, v in zip(self.setters, row):
            if s.comp is None:
                changes[s.field] = int(round(float(v))) if s.integer else float(v)
            else:
                vec = list(changes.get(s.field, getattr(self.base, s.field)))
                vec[s.comp] = float(v)
                changes[s.field] = tuple(vec)
        return self.base.replace(**changes)
