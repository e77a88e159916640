"""Layer 1: terramechanics (pure JAX; no MuJoCo): soil/wheel parameters, the force function, named effects
and the steady-state path."""
from rcast_jax.terramechanics.effects import effect_names, registry
from rcast_jax.terramechanics.forces import ModelSpec, SoilForces, forces_at_slip, slip_ratio, wheel_soil_forces
from rcast_jax.terramechanics.params import Soil, Wheel, load_soil, make_wheel, soil_names
from rcast_jax.terramechanics.steady import solve_sinkage, steady_state

__all__ = ["ModelSpec", "Soil", "SoilForces", "Wheel", "effect_names", "forces_at_slip", "load_soil",
           "make_wheel", "registry", "slip_ratio", "soil_names", "solve_sinkage", "steady_state",
           "wheel_soil_forces"]
