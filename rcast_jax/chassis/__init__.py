"""Layer 2: parametric chassis families -> MJCF -> mujoco.MjModel / mjx.Model."""
from rcast_jax.chassis.families import chassis_from_dict, load_chassis, resolve_chassis_path
from rcast_jax.chassis.model import Layout, Rover, build_rover, mj_model, mjcf, model_fields, variant_axes, with_params

__all__ = ["Layout", "Rover", "build_rover", "chassis_from_dict", "load_chassis", "mj_model", "mjcf",
           "model_fields", "resolve_chassis_path", "variant_axes", "with_params"]
