"""rcast-jax: GPU-vectorised, differentiable planetary-rover mobility simulation (MuJoCo MJX + JAX).

Layers (lower never import higher):
  core, io -> terrain -> contact, terramechanics -> chassis -> sim -> analysis -> scenarios
  -> fitting, discovery, design -> reports -> cli / gui
"""
__version__ = "0.1.0"

__all__ = ["__version__"]
