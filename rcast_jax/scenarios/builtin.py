"""Built-in scenario entries (each registers itself in :mod:`rcast_jax.scenarios.registry`)."""
from __future__ import annotations

import numpy as np

from rcast_jax.scenarios.registry import Param, Scenario, ScenarioResult, frames_from_xpos, register


@register
def _step_descent() -> Scenario:
    def run(cfg, soil, p, progress):
        from rcast_jax import terrain as terrain_lib
        from rcast_jax.chassis.model import build_rover
        from rcast_jax.scenarios import step_descent

        s = step_descent.StepDescentSettings(step_height=p["step_height_m"], n_points=int(p["points"]))
        res = step_descent.run(cfg, s, progress=progress)
        diff = res.mu_dynamic - res.mu_quasistatic
        rover, m = build_rover(cfg, s.dt)
        frames = frames_from_xpos(rover.layout, m, res.frames, res.z, cfg.wheel_radius,
                                  terrain_lib.step(s.step_height, 0.0, "+x"))
        flag = None if np.all(np.isfinite(res.mu_dynamic)) else "non-finite mu (the controller lost the rover)"
        if flag is None and np.nanmax(np.abs(res.mu_dynamic)) >= s.mu_limit - 1e-9:
            flag = "the mu controller saturated (the rover left the set points)"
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


def _trace_result(metrics, traces, rover0, m, terrain, cfg, dt, every, flag):
    """ScenarioResult from a single-environment trace (batch of one)."""
    tr = {k: np.asarray(v)[0] for k, v in traces.items()}
    t = (np.arange(len(tr["x"])) + 1) * every * dt
    series = {"t": t, "x_m": tr["x"], "z_m": tr["z"], "pitch_deg": np.degrees(tr["pitch"]),
              "wheel_load_N": tr["wheel_load_N"], "sinkage_m": tr["sinkage_m"], "slip": tr["slip"],
              "wheel_torque_Nm": tr["torque_Nm"]}
    if np.any(tr["pull_N"] != 0):
        series["drawbar_pull_N"] = tr["pull_N"]
    frames = frames_from_xpos(rover0.layout, m, tr["xpos"], t, cfg.wheel_radius, terrain)
    return ScenarioResult(metrics=metrics, series=series, frames=frames, flag=flag)


def _single(cfg, p, batch_fn, terrain, name):
    from rcast_jax.scenarios.conditions import drive_settings
    every = 20
    settings = drive_settings(name, p, record_every=every)
    res, traces, rover0, m = batch_fn(settings)
    flag = res["flag_reason"].reshape(-1)[0]
    metrics = {k: float(np.asarray(v).reshape(-1)[0]) for k, v in res.items() if k not in ("flag", "flag_reason")}
    return _trace_result(metrics, traces, rover0, m, terrain, cfg, settings.dt, every, flag)


_DRIVE_PARAMS = (Param("rim_speed_m_s", 0.2, 0.01, 2.0, "m/s", "commanded wheel rim speed"),
                 Param("duration_s", 5.0, 0.2, 60.0, "s", "simulated time"))


@register
def _flat_drive() -> Scenario:
    def run(cfg, soil, p, progress):
        from rcast_jax import terrain as terrain_lib
        from rcast_jax.scenarios import mobility
        out = _single(cfg, p, lambda s: mobility.batch_flat_drive([cfg], [soil], settings=s), terrain_lib.flat(0.0),
                      "flat_drive")
        if progress:
            progress(1, 1)
        return out

    return Scenario(name="flat_drive", title="Straight drive on flat soft soil",
                    description="Wheels driven at a rim speed on flat soil: forward speed, slip, sinkage, motor power.",
                    params=_DRIVE_PARAMS, needs_soil=True, runner=run)


@register
def _drawbar_pull() -> Scenario:
    def run(cfg, soil, p, progress):
        from rcast_jax import terrain as terrain_lib
        from rcast_jax.scenarios import mobility
        out = _single(cfg, p, lambda s: mobility.batch_drawbar_pull([cfg], [soil], slip=p["slip"], settings=s),
                      terrain_lib.flat(0.0), "drawbar_pull")
        if progress:
            progress(1, 1)
        return out

    return Scenario(name="drawbar_pull", title="Full-rover drawbar pull on soft soil",
                    description="The chassis is held at v = r omega (1 - s); the holding force is the drawbar pull.",
                    params=_DRIVE_PARAMS + (Param("slip", 0.2, 0.0, 0.9, "-", "imposed slip"),), needs_soil=True,
                    runner=run)


@register
def _slope_climb() -> Scenario:
    def run(cfg, soil, p, progress):
        from rcast_jax import terrain as terrain_lib
        from rcast_jax.scenarios import mobility
        angles = np.linspace(0.0, p["max_angle_deg"], int(p["angles"]))
        res, _, _, _ = mobility.batch_slope_climb([cfg], [soil], angles_deg=angles, rim_speed=p["rim_speed_m_s"],
                                                  duration=p["duration_s"])
        one = _single(cfg, p, lambda s: mobility.batch_flat_drive([cfg], [soil], settings=s), terrain_lib.slope(0.0),
                      "slope_climb")
        one.metrics = {"max_slope_deg": float(res["max_slope_deg"].reshape(-1)[0]),
                       "speed_at_max_m_s": float(res["speed_at_max_m_s"].reshape(-1)[0])}
        one.flag = res["flag_reason"].reshape(-1)[0]
        if progress:
            progress(1, 1)
        return one

    return Scenario(name="slope_climb", title="Slope climb on soft soil (largest gradeable slope)",
                    description="Drive uphill on inclines from 0 to the maximum angle (a batched grid); the largest "
                                "slope climbed at >= 25 % of the rim speed. Trace: the drive on level soil.",
                    params=_DRIVE_PARAMS + (Param("max_angle_deg", 30.0, 1.0, 60.0, "deg", "largest angle tried"),
                                            Param("angles", 7, 2, 40, "-", "angles in the grid")),
                    needs_soil=True, runner=run)


@register
def _step_climb() -> Scenario:
    def run(cfg, soil, p, progress):
        import jax

        from rcast_jax import terrain as terrain_lib
        from rcast_jax.chassis.variants import VariantSpace
        from rcast_jax.scenarios import arrays, mobility
        from rcast_jax.scenarios.conditions import STEP_FIRST_FRACTION, step_edge
        # the largest step: grid + bisection on the array path (the sweep's program, a batch of one)
        plan = arrays.Plan.make(VariantSpace(cfg, ()), "step_climb", p)
        res = jax.device_get(arrays.stage(plan, np.zeros((1, 0), dtype=np.float64 if jax.config.jax_enable_x64
                                                         else np.float32)))
        h = float(res["max_step_m"][0])
        show = h if h > 0 else float(2 * cfg.wheel_radius * STEP_FIRST_FRACTION)
        edge = step_edge(mobility._front_minus_rear(cfg), cfg.wheel_radius)
        one = _single(cfg, p, lambda s: mobility.batch_step_climb([cfg], heights_m=[show], mu=p["mu"], settings=s),
                      terrain_lib.step(show, edge, "+x"), "step_climb")
        one.metrics = {"max_step_m": h, "max_step_over_diameter": h / (2 * cfg.wheel_radius),
                       "reached_cap": float(res["reached_cap"][0]),
                       "mu_needed_quasistatic_at_max_step": mobility.step_climb_mu_needed(cfg, show)}
        if progress:
            progress(1, 1)
        return one

    return Scenario(name="step_climb", title="Step climb on rigid ground (largest step, mu it needs)",
                    description="Drive at steps of increasing height (a batched grid) with Coulomb friction mu; the "
                                "largest step climbed, and the quasi-static mu needed to lift the front wheels.",
                    params=(Param("mu", 0.7, 0.05, 2.0, "-", "wheel-step friction coefficient"),
                            Param("max_height_over_diameter", 1.5, 0.3, 3.0, "-", "largest step tried / wheel diameter"),
                            Param("heights", 6, 2, 30, "-", "step heights in the grid"),
                            Param("resolution_over_diameter", 0.02, 0.0, 0.5, "-",
                                  "bisection after the grid until the climbable height is bracketed this tightly "
                                  "(wheel diameters; 0: the grid alone)"),
                            Param("rim_speed_m_s", 0.2, 0.01, 2.0, "m/s", "commanded wheel rim speed"),
                            Param("duration_s", 8.0, 0.5, 60.0, "s", "simulated time per step")),
                    needs_soil=False, runner=run)


@register
def _step_quasistatic() -> Scenario:
    def run(cfg, soil, p, progress):
        from rcast_jax.scenarios import mobility
        if progress:
            progress(1, 1)
        mu = mobility.step_climb_mu_needed(cfg, p["height_m"], int(p["points"]))
        return ScenarioResult(metrics={"mu_needed": mu}, series={"t": np.zeros(1)})

    return Scenario(name="step_quasistatic", title="Friction needed to climb a step (quasi-static)",
                    description="The friction coefficient the wheels need to lift the front wheels up a step of the "
                                "given height: the max over the climb of the quasi-static equilibrium's mu (smooth in "
                                "the geometry: the optimiser's step objective; the dynamic step climb checks designs).",
                    params=(Param("height_m", 0.2, 0.005, 2.0, "m", "step height"),
                            Param("points", 40, 2, 400, "-", "positions of the front wheel along the climb")),
                    needs_soil=False, runner=run)


@register
def _tipover() -> Scenario:
    def run(cfg, soil, p, progress):
        from rcast_jax.scenarios import mobility
        if progress:
            progress(1, 1)
        return ScenarioResult(metrics=mobility.tipover_angles(cfg), series={"t": np.zeros(1)})

    return Scenario(name="tipover", title="Static tip-over angle",
                    description="Tilt at which the centre of mass leaves the support polygon (lateral, longitudinal).",
                    params=(), needs_soil=False, runner=run)
