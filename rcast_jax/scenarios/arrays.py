"""Scenario batches built from parameter arrays: the path of sweeps and of the optimiser.

One jitted program per scenario and shard shape maps a (variants x parameters) array ``rows``, a soil table
and the scenario's conditions to the batched environments (:func:`build_envs`: model parameters, ground,
terrain, gravity, initial state, all from the same equations as the per-variant path of
:mod:`rcast_jax.scenarios.mobility`), runs the rollouts and reduces them to the scenario's metrics on the
device (:func:`run_stage`). No Python loop over variants, environments or conditions: a batch of 10 and
one of 10,000 compile the same programs and move the same number of arrays between host and device.

Step climb: the climbable height is found on the grid of ``heights`` (as before), then refined by
bisection between the highest step climbed and the next one tried until the bracket is at most
``resolution_over_diameter`` wheel diameters wide; grid and bisection rounds are one ``fori_loop`` over the
same compiled rollout. ``reached_cap`` is 1 where the highest step of the grid was climbed (the true
capability is then at least the reported height).

Validity: rows whose geometry is impossible get a reason code (:class:`rcast_jax.chassis.variants.VariantSpace`),
are simulated as the base design (never NaN, never poisoning the batch) and their metrics are NaN.
"""
from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from rcast_jax.chassis.model import build_rover, with_params
from rcast_jax.chassis.variants import VariantSpace
from rcast_jax.contact.soil import SoilContact
from rcast_jax.core.mjx_import import make_data, mjx
from rcast_jax.core.pytree import pytree_dataclass, stack_host
from rcast_jax.scenarios import conditions as cond
from rcast_jax.scenarios.rover_runs import FLAGS, Env, env_rollout, make_kernel
from rcast_jax.terrain.profile import FAR, ProfileTerrain
from rcast_jax.terramechanics import Wheel

ARRAY_SCENARIOS = ("step_climb", "flat_drive", "drawbar_pull", "slope_climb", "tipover", "step_quasistatic")
STATIC_SCENARIOS = ("tipover", "step_quasistatic")  # no rollout
SOIL_SCENARIOS = ("flat_drive", "drawbar_pull", "slope_climb")


@dataclasses.dataclass(frozen=True)
class Plan:
    """One scenario over a variant space (hashable: the static part of the jitted programs)."""

    space: VariantSpace
    scenario: str
    params: tuple  # sorted (name, value) pairs of the validated scenario parameters

    @staticmethod
    def make(space: VariantSpace, scenario: str, params: dict) -> "Plan":
        if scenario not in ARRAY_SCENARIOS:
            raise ValueError(f"scenario {scenario!r} has no array path; known: {', '.join(ARRAY_SCENARIOS)}")
        if scenario == "step_quasistatic" and space.base.family != "rocker_bogie":
            raise ValueError(f"scenario 'step_quasistatic' has an array path for the rocker_bogie family only, "
                             f"not {space.base.family!r}")
        return Plan(space, scenario, tuple(sorted((k, float(v)) for k, v in params.items())))

    @property
    def p(self) -> dict:
        return dict(self.params)

    @property
    def settings(self):
        return cond.drive_settings(self.scenario, self.p)

    @property
    def needs_soil(self) -> bool:
        return self.scenario in SOIL_SCENARIOS

    def conditions(self) -> np.ndarray:
        """Per-soil conditions: slope angles [deg] of the slope climb, else one condition."""
        if self.scenario == "slope_climb":
            return np.linspace(0.0, self.p["max_angle_deg"], int(self.p["angles"]))
        return np.zeros(1)

    def steps_per_variant(self, n_soils: int) -> int:
        """Simulated env-steps per variant (for progress and throughput figures)."""
        if self.scenario in STATIC_SCENARIOS:
            return 0
        n = int(round(self.settings.duration / self.settings.dt))
        if self.scenario == "step_climb":
            return n * (int(self.p["heights"]) + cond.step_rounds(self.p))
        return n * max(n_soils, 1) * len(self.conditions())


@pytree_dataclass
class Variant:
    """What every scenario needs of one variant (arrays; a batch carries a leading axis)."""

    code: jnp.ndarray
    params: object
    grousers: jnp.ndarray
    grouser_height: jnp.ndarray
    gravity: jnp.ndarray
    q0: jnp.ndarray
    wheelbase: jnp.ndarray
    mass: jnp.ndarray


def soil_table(soils) -> object:
    """The soils stacked into one Soil with a leading axis (one transfer; names unified so they batch)."""
    soils = [s.replace(name="soil") for s in soils]
    return jax.device_put(stack_host(soils))


@functools.lru_cache(maxsize=16)
def _rover(base):
    with jax.ensure_compile_time_eval():  # built eagerly even inside a trace: the cache holds no tracers
        return build_rover(base)[0]


def variant(space: VariantSpace, layout, row) -> Variant:
    """One row -> :class:`Variant` (invalid rows are replaced by the base design; ``code`` says why)."""
    code = space.reason_code(row)
    row = space.sanitize(row, code)
    return Variant(code=code, params=space.params(row), grousers=space.extra(row, "grousers"),
                   grouser_height=space.extra(row, "grouser_height"), gravity=space.extra(row, "gravity"),
                   q0=space.flat_qpos(row, layout), wheelbase=space.wheelbase(row), mass=space.total_mass(row))


def _flat_terrain(dtype):
    return ProfileTerrain(vertices=jnp.asarray([[-FAR, 0.0], [0.0, 0.0], [FAR, 0.0]], dtype), kind="flat")


def _step_terrain(height, edge):
    z = 0.0 * height
    v = jnp.stack([jnp.stack([z - FAR, z]), jnp.stack([edge, z]), jnp.stack([edge, height]),
                   jnp.stack([z + FAR, height])])
    return ProfileTerrain(vertices=v, kind="step")


def _soil_env(v: Variant, soil, slope_deg, slip) -> Env:
    p = v.params
    z = 0.0 * p.wheel_radius
    wheel = Wheel(radius=p.wheel_radius, width=p.wheel_width, grouser_count=v.grousers.astype(z.dtype),
                  grouser_height=v.grouser_height.astype(z.dtype), grouser_angle_deg=z, semi_spherical=z)
    ground = SoilContact(soil=soil, wheel=wheel, damping=jnp.asarray(cond.SOIL_DAMPING, z.dtype), spec=cond.SOIL_SPEC)
    return Env(params=p, ground=ground, terrain=_flat_terrain(z.dtype), gravity=cond.slope_gravity(v.gravity, slope_deg),
               slip=slip + z, q0=v.q0)


def _step_env(plan: Plan, v: Variant, height) -> Env:
    p = v.params
    edge = cond.step_edge(v.wheelbase, p.wheel_radius)
    return Env(params=p, ground=cond.rigid_ground(plan.p["mu"]), terrain=_step_terrain(height, edge),
               gravity=cond.slope_gravity(v.gravity, 0.0 * v.gravity), slip=0.0 * v.gravity, q0=v.q0)


def build_variants(space: VariantSpace, rows) -> Variant:
    """Rows (N, P) -> a batch of :class:`Variant` (N,)."""
    layout = _rover(space.base).layout
    return jax.vmap(lambda r: variant(space, layout, r))(rows)


def build_envs(plan: Plan, rows, soils=None, heights=None) -> Env:
    """The batched environments of ``plan`` for rows (N, P): leading axes (N, S, A) for the soil scenarios
    (soils x conditions), (N,) for the step climb at ``heights`` (N,) [m]."""
    return _envs_from(plan, build_variants(plan.space, rows), rows.dtype, soils, heights)


def _envs_from(plan: Plan, vs: Variant, dtype, soils=None, heights=None) -> Env:
    if plan.scenario == "step_climb":
        return jax.vmap(lambda v, h: _step_env(plan, v, h))(vs, heights)
    angles = jnp.asarray(plan.conditions(), dtype=dtype)
    slip = plan.p.get("slip", 0.0) if plan.scenario == "drawbar_pull" else 0.0
    per_soil = lambda v, s: jax.vmap(lambda a: _soil_env(v, s, a, slip))(angles)  # noqa: E731
    return jax.vmap(lambda v: jax.vmap(lambda s: per_soil(v, s))(soils))(vs)


def _nan_flagged(metrics: dict, flag, code) -> dict:
    """NaN every metric of a flagged (diverged) environment or an invalid variant; flag -1 for invalid ones."""
    code = code.reshape(code.shape + (1,) * (flag.ndim - code.ndim))
    out = {k: jnp.where((flag > 0) | (code > 0), jnp.nan, v) for k, v in metrics.items()}
    out["flag"] = jnp.where(code > 0, -1, flag).astype(jnp.int32)
    return out


def _rollout_batch(plan: Plan, envs: Env):
    """Rollout metrics of every environment; ``envs`` may carry several leading batch axes, which are
    flattened into one (the layout of the per-variant path's kernel) and restored afterwards."""
    one, _, _ = env_rollout(plan.space.base, plan.settings)
    lead = envs.slip.shape  # slip is a scalar per environment: its shape is the batch shape
    flat = jax.tree_util.tree_map(lambda x: x.reshape((-1,) + x.shape[len(lead):]), envs)
    out = jax.vmap(lambda e: one(e)[0])(flat)
    return jax.tree_util.tree_map(lambda x: x.reshape(lead + x.shape[1:]), out)


def run_stage(plan: Plan, rows, soils=None) -> dict:
    """Metrics of ``plan`` for rows (N, P) (traceable; :func:`stage` is the jitted form). Soil scenarios give
    (N, S) arrays, the step climb and tip-over (N,); plus ``code`` (N,) and ``mass_kg`` (N,)."""
    vs = build_variants(plan.space, rows)
    if plan.scenario == "tipover":
        out = _tipover(plan, vs)
    elif plan.scenario == "step_quasistatic":
        out = _step_quasistatic(plan, vs)
    elif plan.scenario == "step_climb":
        out = _step_climb(plan, vs)
    else:
        out = _soil_metrics(plan, rows, soils, vs)
    out["code"] = vs.code
    out["mass_kg"] = vs.mass
    return out


_stage_jit = jax.jit(run_stage, static_argnums=(0,))


def stage(plan: Plan, rows, soils=None) -> dict:
    """:func:`run_stage` dispatched as compiled programs (asynchronously; fetch with ``jax.device_get``).
    The soil scenarios run as three programs: build the environments, the scenario's rollout kernel (the
    very program :func:`rcast_jax.scenarios.rover_runs.make_kernel` gives the per-variant path, so both
    paths round alike), reduce to metrics. The step climb and the tip-over are one program each."""
    if plan.scenario not in SOIL_SCENARIOS:
        return _stage_jit(plan, rows, soils)
    envs, vs = _soil_envs_jit(plan, rows, soils)
    out, _ = make_kernel(plan.space.base, plan.settings)[0](envs)
    return _soil_post_jit(plan, out, vs)


@functools.partial(jax.jit, static_argnums=(0,))
def _soil_envs_jit(plan: Plan, rows, soils):
    vs = build_variants(plan.space, rows)
    envs = _envs_from(plan, vs, rows.dtype, soils)
    return jax.tree_util.tree_map(lambda x: x.reshape((-1,) + x.shape[3:]), envs), vs


@functools.partial(jax.jit, static_argnums=(0,))
def _soil_post_jit(plan: Plan, out: dict, vs: Variant) -> dict:
    n = vs.code.shape[0]
    r = jax.tree_util.tree_map(lambda x: x.reshape((n, -1, len(plan.conditions())) + x.shape[1:]), out)
    m = _soil_reduce(plan, r, vs)
    m["code"], m["mass_kg"] = vs.code, vs.mass
    return m


def _soil_metrics(plan: Plan, rows, soils, vs: Variant) -> dict:
    return _soil_reduce(plan, _rollout_batch(plan, _envs_from(plan, vs, rows.dtype, soils)), vs)


def _soil_reduce(plan: Plan, r: dict, vs: Variant) -> dict:
    """Metrics of the soil scenarios from the rollouts ``r`` (leaves (N, S, A))."""
    weight = (vs.mass * vs.gravity)[:, None, None]
    flag = r["flag"]
    if plan.scenario == "flat_drive":
        m = {"speed_m_s": r["speed_m_s"], "slip": r["slip"], "sinkage_m": r["sinkage_m"], "power_W": r["power_W"],
             "cost_of_transport": r["power_W"] / (weight * jnp.maximum(r["speed_m_s"], 1e-6))}
        return _nan_flagged({k: v[:, :, 0] for k, v in m.items()}, flag[:, :, 0], vs.code)
    if plan.scenario == "drawbar_pull":
        m = {"drawbar_pull_N": r["drawbar_pull_N"], "drawbar_pull_over_weight": r["drawbar_pull_N"] / weight,
             "sinkage_m": r["sinkage_m"]}
        return _nan_flagged({k: v[:, :, 0] for k, v in m.items()}, flag[:, :, 0], vs.code)
    # slope climb: the largest angle climbed at >= SLOPE_MIN_SPEED x the rim speed, and the speed there
    ang = jnp.asarray(plan.conditions(), dtype=vs.mass.dtype)
    speed = r["speed_m_s"]
    ok = (speed >= cond.SLOPE_MIN_SPEED * plan.settings.rim_speed) & (flag == 0)
    best = jnp.argmax(jnp.where(ok, ang, -jnp.inf), axis=-1)
    anyok = ok.any(-1)
    m = {"max_slope_deg": jnp.where(anyok, ang[best], jnp.nan),
         "speed_at_max_m_s": jnp.where(anyok, jnp.take_along_axis(speed, best[..., None], -1)[..., 0], jnp.nan)}
    return _nan_flagged(m, jnp.where((flag > 0).all(-1), flag.max(-1), 0), vs.code)


def _step_climb(plan: Plan, vs: Variant) -> dict:
    p = plan.p
    fr = cond.step_fractions(p)
    n_grid, n_rounds = len(fr), cond.step_rounds(p)
    r = vs.params.wheel_radius
    diam = 2.0 * r
    grid = jnp.asarray(fr, dtype=r.dtype)[None, :] * diam[:, None]  # (N, H) [m]
    edge = cond.step_edge(vs.wheelbase, r)
    cols = jnp.arange(n_grid)
    one, _, _ = env_rollout(plan.space.base, plan.settings)

    def probe(h):
        out = jax.vmap(lambda v, hh: one(_step_env(plan, v, hh))[0])(vs, h)
        ok = cond.on_top(out["wheel_centres"], edge, h, r) & (out["flag"] == 0)
        return ok, out["flag"]

    def bracket(ok_grid):
        top = jnp.max(jnp.where(ok_grid, cols, -1), axis=1)  # highest grid step climbed (-1: none)
        lo = jnp.where(top >= 0, jnp.take_along_axis(grid, jnp.maximum(top, 0)[:, None], 1)[:, 0], 0.0)
        hi = jnp.take_along_axis(grid, jnp.minimum(top + 1, n_grid - 1)[:, None], 1)[:, 0]
        return lo, hi

    def body(k, carry):
        ok_grid, all_flagged, flag_max, lo, hi = carry
        in_grid = k < n_grid
        h = jnp.where(in_grid, jnp.take(grid, jnp.minimum(k, n_grid - 1), axis=1), 0.5 * (lo + hi))
        ok, flag = probe(h)
        ok_grid = jnp.where(in_grid & (cols == k)[None, :], ok[:, None], ok_grid)
        lo_g, hi_g = bracket(ok_grid)
        lo = jnp.where(in_grid, lo_g, jnp.where(ok, h, lo))
        hi = jnp.where(in_grid, hi_g, jnp.where(ok, hi, h))
        return ok_grid, all_flagged & (flag > 0), jnp.maximum(flag_max, flag), lo, hi

    n = r.shape[0]
    init = (jnp.zeros((n, n_grid), bool), jnp.ones(n, bool), jnp.zeros(n, jnp.int32), jnp.zeros_like(r),
            jnp.zeros_like(r))
    ok_grid, all_flagged, flag_max, lo, hi = jax.lax.fori_loop(0, n_grid + n_rounds, body, init)
    m = {"max_step_m": lo, "max_step_over_diameter": lo / diam, "bracket_over_diameter": (hi - lo) / diam,
         "reached_cap": ok_grid[:, -1].astype(r.dtype)}
    return _nan_flagged(m, jnp.where(all_flagged, flag_max, 0), vs.code)


def _tipover(plan: Plan, vs: Variant) -> dict:
    """Static tip-over angles from the support polygon and the centre of mass of the flat-ground pose, and the
    pose's static geometry (clearance, wheelbase, track, envelope) (forward kinematics in MJX; the per-variant
    path uses C MuJoCo's mj_kinematics and mj_comPos)."""
    from rcast_jax.chassis.envelope import frame_bodies, static_geometry
    rover0 = _rover(plan.space.base)
    lay = rover0.layout
    frames = frame_bodies(lay, rover0.mx.nbody)

    def one(v: Variant):
        rover = with_params(rover0, plan.space.base, v.params)
        d = make_data(rover.mx).replace(qpos=v.q0)
        d = mjx.kinematics(rover.mx, d)
        mass = rover.mx.body_mass
        com = jnp.sum(mass[:, None] * d.xipos, axis=0) / jnp.sum(mass)
        contacts = d.xpos[jnp.asarray(lay.wheel_body)] - (jnp.asarray([0.0, 0.0, 1.0]) * v.params.wheel_radius)[None, :]
        h = com[2] - jnp.mean(contacts[:, 2])
        y_l, y_r = jnp.max(contacts[:, 1]), jnp.min(contacts[:, 1])
        x_f, x_r = jnp.max(contacts[:, 0]), jnp.min(contacts[:, 0])
        lat = jnp.degrees(jnp.arctan2(jnp.minimum(y_l - com[1], com[1] - y_r), h))
        lon = jnp.degrees(jnp.arctan2(jnp.minimum(x_f - com[0], com[0] - x_r), h))
        geo = static_geometry(d.xpos, d.xmat[lay.chassis_body], lay.chassis_body, lay.wheel_body, frames,
                              v.params.wheel_radius, v.params.wheel_width, v.params.body_com, v.params.body_size)
        return {"tipover_lateral_deg": lat, "tipover_longitudinal_deg": lon, "com_height_m": h,
                "tipover_min_deg": jnp.minimum(lat, lon), **geo}

    m = jax.vmap(one)(vs)
    return _nan_flagged(m, jnp.zeros_like(vs.code), vs.code)


def _step_quasistatic(plan: Plan, vs: Variant) -> dict:
    """Friction needed to climb a step (:func:`rcast_jax.analysis.quasistatic_xp.step_climb_mu_needed`)."""
    from rcast_jax.analysis.quasistatic_xp import step_climb_mu_needed
    h, n = plan.p["height_m"], int(plan.p["points"])
    mu = jax.vmap(lambda p, g: step_climb_mu_needed(p, g, jnp.asarray(h, g.dtype), n))(vs.params, vs.gravity)
    return _nan_flagged({"mu_needed": mu}, jnp.zeros_like(vs.code), vs.code)


def flag_text(codes) -> np.ndarray:
    """Readable divergence reasons of flag codes (host side; '' for none and for invalid rows)."""
    table = np.array([FLAGS[k] or "" for k in sorted(FLAGS)] + [""], dtype=object)
    c = np.asarray(codes)
    return table[np.where((c >= 0) & (c < len(FLAGS)), c, len(FLAGS))]
