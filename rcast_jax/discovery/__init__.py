"""Layer 6: the discovery workflow (name the missing physical effect, add it, show the gap shrink)."""
from rcast_jax.discovery.workflow import DiscoveryResult, DiscoverySettings, discover

__all__ = ["DiscoveryResult", "DiscoverySettings", "discover"]
