"""Layer 0: helpers every other layer may use (PyTree dataclasses, config errors, safe maths).

Nothing in here imports any other ``rcast_jax`` sub-package.
"""
from rcast_jax.core.errors import ConfigError, DataError
from rcast_jax.core.pytree import pytree_dataclass, static_field

__all__ = ["ConfigError", "DataError", "pytree_dataclass", "static_field"]
