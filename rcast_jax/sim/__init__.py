"""Layer 3: MJX stepping with our own wheel-ground forces, controllers and rollouts."""
from rcast_jax.sim.step import (
    StepOutput,
    chassis_pose,
    differential_qfrc,
    initial_data,
    step,
    wheel_pd_torque,
    wheel_states,
)

__all__ = ["StepOutput", "chassis_pose", "differential_qfrc", "initial_data", "step", "wheel_pd_torque",
           "wheel_states"]
