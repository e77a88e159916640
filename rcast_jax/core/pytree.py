"""Frozen PyTree dataclasses with an explicit static / differentiable split.

Follows equinox ``field(static=True)`` and Brax ``struct.field(pytree_node=False)``: fields marked with
:func:`static_field` are part of the tree *structure* (changing them recompiles); all other fields are
leaves (differentiable and batchable with ``jax.vmap``).
"""
from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

import jax

T = TypeVar("T")


def static_field(**kwargs: Any) -> Any:
    """A dataclass field that is static (tree metadata, hashed into the compiled program)."""
    metadata = dict(kwargs.pop("metadata", {}) or {})
    metadata["static"] = True
    return dataclasses.field(metadata=metadata, **kwargs)


def pytree_dataclass(cls: type[T]) -> type[T]:
    """Decorator: frozen dataclass registered as a JAX PyTree.

    Leaves are the non-static fields; ``replace`` returns a modified copy.
    """
    cls = dataclasses.dataclass(frozen=True)(cls)
    fields = dataclasses.fields(cls)
    data = [f.name for f in fields if not f.metadata.get("static", False)]
    meta = [f.name for f in fields if f.metadata.get("static", False)]
    jax.tree_util.register_dataclass(cls, data_fields=data, meta_fields=meta)

    def replace(self, **changes):
        return dataclasses.replace(self, **changes)

    cls.replace = replace  # type: ignore[attr-defined]
    return cls


def stack_host(trees, dtype=None):
    """Stack a sequence of same-structure pytrees leaf by leaf into numpy arrays with a leading axis (on the
    host: one ``jax.device_put`` of the result then moves each leaf once)."""
    import numpy as np
    return jax.tree_util.tree_map(lambda *x: np.stack([np.asarray(v, dtype=dtype) for v in x]), *trees)
