"""Layer 6: figures and reports (matplotlib is an optional extra: ``pip install rcast-jax[plot]``)."""
