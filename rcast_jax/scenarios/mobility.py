"""Mobility scenarios on full rovers, batched: flat soft-soil drive, slope climb, drawbar pull, step climb,
static tip-over. Each ``batch_*`` takes a list of chassis variants (one structure) and soils and returns
metric arrays of shape (n_variants, n_soils); the registry entries run a single case with traces.

Conventions: wheel-soil forces from the terramechanics model (base + ``grouser_thrust``, so grousered
treads count; a smooth wheel's lug term is exactly zero), rigid obstacles by penalty contact with
regularised Coulomb friction. SI units; metric names end in their unit.
"""
from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from rcast_jax import terrain as terrain_lib
from rcast_jax.contact.soil import SoilContact
from rcast_jax.scenarios import conditions as cond
from rcast_jax.scenarios.conditions import SOIL_DAMPING, SOIL_SPEC
from rcast_jax.scenarios.rover_runs import DriveSettings, Env, flag_names, gravity_vector, initial_pose, make_kernel, \
    run_sharded, stack_envs
from rcast_jax.terramechanics import Wheel


def tread(cfg) -> Wheel:
    f = lambda x: jnp.asarray(float(x))  # noqa: E731
    return Wheel(radius=f(cfg.wheel_radius), width=f(cfg.wheel_width), grouser_count=f(cfg.grousers),
                 grouser_height=f(cfg.grouser_height), grouser_angle_deg=f(0.0), semi_spherical=f(0.0))


def _soil_ground(cfg, soil):
    # the name is static tree metadata: unify it so that different soils stack into one batch
    return SoilContact(soil=soil.replace(name="soil"), wheel=tread(cfg), damping=jnp.asarray(SOIL_DAMPING), spec=SOIL_SPEC)


def _run(cfgs, make_env, conditions, settings: DriveSettings, base=None):
    """Build envs for every (variant, condition), run one batch, return (results dict, traces, kernel info).

    ``base``: the config whose structure compiles the kernel (default: the first variant); passing the same
    base for every shard of a sweep reuses one compiled program."""
    run, rover0, m = make_kernel(base or cfgs[0], settings)
    envs = [make_env(cfg, rover0.layout, c) for cfg in cfgs for c in conditions]
    out, traces = run_sharded(run, stack_envs(envs))
    out = {k: np.asarray(v) for k, v in out.items()}
    return out, traces, rover0, m


def _reshape(x, n_var, n_cond):
    return np.asarray(x).reshape((n_var, n_cond) + np.shape(x)[1:])


# ------------------------------------------------------------------------------------------- flat drive
def batch_flat_drive(cfgs, soils, rim_speed=0.2, duration=5.0, settings: DriveSettings | None = None, base=None):
    """Straight drive on flat soft soil at a commanded rim speed: speed, slip, sinkage, motor power."""
    s = settings or DriveSettings(rim_speed=rim_speed, duration=duration, dt=cond.DT)
    flat = terrain_lib.flat(0.0)

    def env(cfg, layout, soil):
        q0 = initial_pose(cfg, layout, 0.0, 0.0, depth=0.0)
        return Env(params=cfg.params(), ground=_soil_ground(cfg, soil), terrain=flat,
                   gravity=jnp.asarray(gravity_vector(cfg.gravity)), slip=jnp.asarray(0.0), q0=jnp.asarray(q0))

    out, traces, rover0, m = _run(cfgs, env, soils, s, base)
    nv, ns = len(cfgs), len(soils)
    res = {k: _reshape(out[k], nv, ns) for k in ("speed_m_s", "slip", "sinkage_m", "power_W", "flag")}
    weight = np.array([c.total_mass * c.gravity for c in cfgs])[:, None]
    res["cost_of_transport"] = res["power_W"] / (weight * np.maximum(res["speed_m_s"], 1e-6))
    return _finish(res), traces, rover0, m


# ------------------------------------------------------------------------------------------- slope climb
def batch_slope_climb(cfgs, soils, angles_deg=(0, 5, 10, 15, 20, 25, 30), rim_speed=0.2, duration=5.0,
                      settings: DriveSettings | None = None, base=None):
    """Largest gradeable slope: drive uphill on each incline (gravity tilted; an infinite slope); a slope
    is climbed when the mean uphill speed over the last 1.5 s is at least 25 % of the rim speed."""
    s = settings or DriveSettings(rim_speed=rim_speed, duration=duration, dt=cond.DT)
    flat = terrain_lib.flat(0.0)
    conds = [(soil, a) for soil in soils for a in angles_deg]

    def env(cfg, layout, c):
        soil, a = c
        q0 = initial_pose(cfg, layout, 0.0, 0.0, depth=0.0)
        return Env(params=cfg.params(), ground=_soil_ground(cfg, soil), terrain=flat,
                   gravity=jnp.asarray(gravity_vector(cfg.gravity, math.radians(a))), slip=jnp.asarray(0.0),
                   q0=jnp.asarray(q0))

    out, traces, rover0, m = _run(cfgs, env, conds, s, base)
    nv, ns, na = len(cfgs), len(soils), len(angles_deg)
    speed = out["speed_m_s"].reshape(nv, ns, na)
    flag = out["flag"].reshape(nv, ns, na)
    ok = (speed >= cond.SLOPE_MIN_SPEED * s.rim_speed) & (flag == 0)
    ang = np.asarray(angles_deg, dtype=float)
    best = np.argmax(np.where(ok, ang, -np.inf), axis=-1)
    anyok = ok.any(-1)
    max_slope = np.where(anyok, ang[best], np.nan)
    speed_at = np.where(anyok, np.take_along_axis(speed, best[..., None], -1)[..., 0], np.nan)
    return _finish({"max_slope_deg": max_slope, "speed_at_max_m_s": speed_at,
                    "flag": np.where((flag > 0).all(-1), flag.max(-1), 0)}), traces, rover0, m


# ------------------------------------------------------------------------------------------- drawbar pull
def batch_drawbar_pull(cfgs, soils, slip=0.2, rim_speed=0.2, duration=5.0, settings: DriveSettings | None = None, base=None):
    """Full-rover drawbar pull: the chassis is held at v = r omega (1 - s) by a horizontal force; the
    force it takes (positive: the rover pulls) is the drawbar pull at slip s."""
    s = settings or DriveSettings(rim_speed=rim_speed, duration=duration, dt=cond.DT, pull=True)
    flat = terrain_lib.flat(0.0)

    def env(cfg, layout, soil):
        q0 = initial_pose(cfg, layout, 0.0, 0.0, depth=0.0)
        return Env(params=cfg.params(), ground=_soil_ground(cfg, soil), terrain=flat,
                   gravity=jnp.asarray(gravity_vector(cfg.gravity)), slip=jnp.asarray(float(slip)), q0=jnp.asarray(q0))

    out, traces, rover0, m = _run(cfgs, env, soils, s, base)
    nv, ns = len(cfgs), len(soils)
    dp = _reshape(out["drawbar_pull_N"], nv, ns)
    weight = np.array([c.total_mass * c.gravity for c in cfgs])[:, None]
    return _finish({"drawbar_pull_N": dp, "drawbar_pull_over_weight": dp / weight,
                    "sinkage_m": _reshape(out["sinkage_m"], nv, ns), "flag": _reshape(out["flag"], nv, ns)}), \
        traces, rover0, m


# ------------------------------------------------------------------------------------------- step climb
def batch_step_climb(cfgs, heights_m=None, mu=0.7, rim_speed=0.2, duration=8.0, settings: DriveSettings | None = None,
                     fractions=None, base=None):
    """Largest step climbed on rigid ground with Coulomb friction mu: the rover drives at a step of each
    height (front wheels 5 cm short of the face); climbed when every wheel ends on the upper level.

    Heights: absolute ``heights_m`` (the same for every variant) or ``fractions`` of each variant's wheel
    diameter (default 0.25 ... 2.0 in 8 steps)."""
    s = settings or DriveSettings(rim_speed=rim_speed, duration=duration, dt=cond.DT, max_torque=cond.STEP_MAX_TORQUE)
    if heights_m is not None:
        conds = [("abs", float(h)) for h in heights_m]
    else:
        conds = [("rel", float(f)) for f in (fractions if fractions is not None else np.linspace(0.25, 2.0, 8))]
    ground = cond.rigid_ground(float(mu))

    def height(cfg, c):
        return c[1] if c[0] == "abs" else c[1] * 2.0 * cfg.wheel_radius

    def edge(cfg):
        return cond.step_edge(_front_minus_rear(cfg), cfg.wheel_radius)

    def env(cfg, layout, c):
        q0 = initial_pose(cfg, layout, 0.0, 0.0, depth=0.0)
        return Env(params=cfg.params(), ground=ground,
                   terrain=terrain_lib.step(height(cfg, c), edge_x=edge(cfg), upper="+x"),
                   gravity=jnp.asarray(gravity_vector(cfg.gravity)), slip=jnp.asarray(0.0), q0=jnp.asarray(q0))

    out, traces, rover0, m = _run(cfgs, env, conds, s, base)
    nv, nh = len(cfgs), len(conds)
    centres = out["wheel_centres"].reshape(nv, nh, -1, 3)
    edges = np.array([[edge(c)] * nh for c in cfgs])
    hh = np.array([[height(cfg, c) for c in conds] for cfg in cfgs])
    radius = np.array([c.wheel_radius for c in cfgs])[:, None]
    flags = out["flag"].reshape(nv, nh)
    ok = cond.on_top(centres, edges, hh, radius) & (flags == 0)
    hmax = np.where(ok.any(-1), np.max(np.where(ok, hh, -np.inf), axis=-1), 0.0)
    diam = 2 * radius[:, 0]
    return _finish({"max_step_m": hmax, "max_step_over_diameter": hmax / diam,
                    "flag": np.where((flags > 0).all(-1), flags.max(-1), 0)}), traces, rover0, m


def _front_minus_rear(cfg) -> float:
    from rcast_jax.chassis.rocker_bogie import planar_wheel_centres, pose_for_heights
    q = _qs(cfg)
    pitch, bog = pose_for_heights(q, 0.0, 0.0, 0.0)
    c = planar_wheel_centres(q, pitch, bog)
    return float(c["front"][0] - c["rear"][0])


def _qs(cfg):
    from rcast_jax.chassis import families
    return families.family(cfg.family).quasistatic_config(cfg)


def step_climb_mu_needed(cfg, height: float, n: int = 40) -> float:
    """Quasi-static friction coefficient needed to lift the front wheels up a step of ``height``
    (front wheel against the face, then on the corner; rear and middle wheels on the lower level):
    max over the climb of the mu of static equilibrium. Rocker-bogie analysis of the equivalent geometry."""
    from rcast_jax.analysis import quasistatic
    q = _qs(cfg)
    r = q.wheel_radius
    mus = []
    for z in np.linspace(0.0, height, n + 2)[1:-1]:
        if height - z > r:
            alpha = 0.5 * math.pi
        else:
            alpha = math.acos(max(-1.0, min(1.0, (z + r - height) / r)))
        try:
            mus.append(quasistatic.solve(q, (0.0, 0.0, z), (0.0, 0.0, alpha)).mu)
        except ValueError:
            return float("nan")
    return float(max(mus))


# ------------------------------------------------------------------------------------------- tip-over
def tipover_angles(cfg) -> dict:
    """Static tip-over angles [deg] on flat ground from the support polygon and the centre of mass:
    about a side (lateral) and about the front or rear axle line (longitudinal), atan(edge distance / COM
    height). The COM is MuJoCo's subtree centre of mass of the flat-ground pose. Also the static geometry of
    that pose (:func:`rcast_jax.chassis.envelope.static_geometry`: clearance, wheelbase, track, envelope)."""
    import mujoco

    from rcast_jax.chassis import mj_model
    from rcast_jax.chassis.model import build_rover
    rover, m = build_rover(cfg)
    d = mujoco.MjData(m)
    d.qpos[:] = initial_pose(cfg, rover.layout, 0.0, 0.0)
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    com = d.subtree_com[rover.layout.chassis_body].copy()
    wc = d.xpos[list(rover.layout.wheel_body)].copy()
    contacts = wc - np.array([0.0, 0.0, cfg.wheel_radius])
    h = com[2] - contacts[:, 2].mean()
    y_left, y_right = contacts[:, 1].max(), contacts[:, 1].min()
    x_front, x_rear = contacts[:, 0].max(), contacts[:, 0].min()
    lateral = math.degrees(math.atan2(min(y_left - com[1], com[1] - y_right), h))
    longitudinal = math.degrees(math.atan2(min(x_front - com[0], com[0] - x_rear), h))
    del mj_model
    from rcast_jax.chassis.envelope import frame_bodies, static_geometry
    lay = rover.layout
    geo = static_geometry(d.xpos.copy(), d.xmat[lay.chassis_body].reshape(3, 3), lay.chassis_body, lay.wheel_body,
                          frame_bodies(lay, m.nbody), cfg.wheel_radius, cfg.wheel_width, np.asarray(cfg.body_com),
                          np.asarray(cfg.body_size))
    return {"tipover_lateral_deg": lateral, "tipover_longitudinal_deg": longitudinal,
            "com_height_m": float(h), "tipover_min_deg": min(lateral, longitudinal),
            **{k: float(v) for k, v in geo.items()}}


def _finish(res: dict) -> dict:
    """NaN the metrics of flagged environments, add readable flag names."""
    flag = np.asarray(res.pop("flag"))
    for k, v in res.items():
        res[k] = np.where(flag > 0, np.nan, np.asarray(v, dtype=float))
    res["flag"] = flag
    res["flag_reason"] = np.array(flag_names(flag), dtype=object).reshape(flag.shape)
    return res


del dataclasses
