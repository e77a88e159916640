"""Layer 5: gradient-based fitting of soil (and effect) parameters to single-wheel data, with uncertainty."""
from rcast_jax.fitting.api import DEFAULT_FREE, FitReport, fit_dataset
from rcast_jax.fitting.engine import FitSettings, fit, fit_many

__all__ = ["DEFAULT_FREE", "FitReport", "FitSettings", "fit", "fit_dataset", "fit_many"]
