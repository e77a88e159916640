"""Layer 3: analyses that need no time integration (quasi-static rocker-bogie statics)."""
from rcast_jax.analysis.quasistatic import QuasiStaticResult, solve, step_descent_contacts, step_descent_curve

__all__ = ["QuasiStaticResult", "solve", "step_descent_contacts", "step_descent_curve"]
