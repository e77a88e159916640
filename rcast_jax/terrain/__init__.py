"""Layer 1: terrain geometry.

One interface for every terrain (after jaxsim ``terrain/terrain.py``): ``height(x, y)``, ``normal(x, y)``
and ``wheel_contacts(center, axle, radius)`` returning a fixed-size :class:`Contacts` set, so wheel-ground
force models never ask which terrain they are on.
"""
from rcast_jax.terrain.profile import (
    Contacts,
    ProfileTerrain,
    flat,
    from_profile,
    slope,
    step,
)

__all__ = ["Contacts", "ProfileTerrain", "flat", "from_profile", "slope", "step"]
