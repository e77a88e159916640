"""Built-in scenario entries (each registers itself in :mod:`rcast_jax.scenarios.registry`)."""
from __future__ import annotations

import numpy as np

from rcast_jax.scenarios.registry import Param, Scenario, ScenarioResult, frames_from_xpos, register


@register
def _step_descent() -> Scenario:
    def run(cfg, soil, p, progress):
        from rcast_jax import terrain as terrain_lib
        from rcast_jax.chassis import mj_model
        from rcast_jax.chassis.model import build_rover
        from rcast_jax.scenarios import step_descent

        s = step_descent.StepDescentSettings(step_height=p["step_height_m"], n_points=int(p["points"]))
        res = step_descent.run(cfg, s, progress=progress)
        diff = res.mu_dynamic - res.mu_quasistatic
        rover, m = build_rover(cfg, s.dt)
        frames = frames_from_xpos(rover.layout, m, res.frames, res.z, cfg.wheel_radius,
                                  terrain_lib.step(s.step_height, 0.0, "+x"))
        flag = None if np.all(np.isfinite(res.mu_dynamic)) else "non-finite mu (the controller lost the rover)"
        return ScenarioResult(
            metrics={"max_mu_quasistatic": float(np.nanmax(res.mu_quasistatic)),
                     "max_mu_dynamic": float(np.nanmax(res.mu_dynamic)),
                     "max_abs_mu_difference": float(np.nanmax(np.abs(diff)))},
            series={"t": res.z, "z_m": res.z, "mu_quasistatic": res.mu_quasistatic, "mu_dynamic": res.mu_dynamic,
                    "z_measured_m": res.z_measured},
            frames=frames, flag=flag)

    return Scenario(
        name="step_descent", title="Step descent (paper Fig. 5)",
        description="Back down a rigid step; a PID controller on mu holds each rear-wheel height; mu(z) against "
                    "the quasi-static rocker-bogie analysis (series axis: rear-wheel height z).",
        params=(Param("step_height_m", 0.30, 0.02, 1.0, "m", "step height d"),
                Param("points", 29, 5, 60, "-", "set points strictly inside (0, d)")),
        needs_soil=False, runner=run)


@register
def _testbed() -> Scenario:
    def run(cfg, soil, p, progress):
        from rcast_jax.scenarios import testbed
        from rcast_jax.terramechanics import ModelSpec, make_wheel

        wheel = make_wheel(cfg.wheel_radius, cfg.wheel_width, cfg.grousers, cfg.grouser_height)
        slips = np.linspace(p["slip_min"], p["slip_max"], int(p["slips"]))
        spec = ModelSpec(effects=("grouser_thrust",) if cfg.grousers else ())
        ds = testbed.run([soil], [soil.name], [wheel], [cfg.name], [p["load_N"]], slips, "steady", spec,
                         testbed.TestbedSettings(trials=1, variability=0.0), progress)
        return ScenarioResult(
            metrics={"max_drawbar_pull_N": float(np.max(ds.drawbar_pull_N)),
                     "sinkage_at_max_slip_m": float(ds.sinkage_m[-1])},
            series={"t": ds.slip, "slip": ds.slip, "drawbar_pull_N": ds.drawbar_pull_N, "torque_Nm": ds.torque_Nm,
                    "sinkage_m": ds.sinkage_m})

    return Scenario(
        name="single_wheel_testbed", title="Single-wheel testbed",
        description="One wheel of the chassis (its radius, width, grousers) on the soil: drawbar pull, torque and "
                    "sinkage against slip, steady-state path (series axis: slip).",
        params=(Param("load_N", 50.0, 1.0, 5000.0, "N", "vertical load"),
                Param("slip_min", 0.05, -0.9, 0.9, "-", "first slip"),
                Param("slip_max", 0.7, -0.9, 0.95, "-", "last slip"),
                Param("slips", 12, 2, 60, "-", "number of slips")),
        needs_soil=True, runner=run)
