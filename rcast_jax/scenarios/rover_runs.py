"""Batched full-rover rollouts: one compiled, vmapped kernel over chassis variants x soils x conditions.

Every environment of a batch shares the chassis *structure* (family, locked joints); link lengths,
pivot positions, masses, wheel radius and width, treads, soils, terrain parameters and gravity differ per
environment (model fields rebuilt in JAX per variant, :func:`rcast_jax.chassis.model.with_params`).

Per step: wheel motors are stiff speed servos tracking a rim speed command (torque-limited: a motor that
saturates stalls, as a real one does), walking/steering joints are held, an optional horizontal pull
controller holds the chassis at a set forward speed (drawbar pull tests). Divergence is detected per
environment and never spreads (environments are independent lanes): NaN state, runaway penetration
(sinkage > 0.8 r) or flipped over (chassis z-axis below 60 deg from vertical); the flag is sticky and the
flagged environment's metrics are reported as NaN with the reason.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from rcast_jax.chassis import build_rover, families, with_params
from rcast_jax.core.pytree import pytree_dataclass, stack_host
from rcast_jax.sim.control import actuator_controls, hold_gains
from rcast_jax.sim.step import initial_data, step

FLAGS = {0: None, 1: "non-finite state (NaN)", 2: "runaway penetration (sinkage > 0.8 wheel radius)",
         3: "flipped over (chassis tilted more than 60 deg)"}


@dataclasses.dataclass(frozen=True)
class DriveSettings:
    dt: float = 1.0e-3
    duration: float = 4.0
    average_time: float = 1.5
    rim_speed: float = 0.1          # commanded wheel rim speed r omega [m/s]
    max_torque: float = 40.0        # motor torque limit per wheel [N m]
    servo_kp: float = 200.0         # wheel position-trajectory servo [N m/rad]
    servo_kd: float = 20.0          # [N m s/rad]
    pull: bool = False              # hold the chassis at rim_speed (1 - slip) with a horizontal force
    pull_kp: float = 4.0e4
    pull_kd: float = 4.0e3
    record_every: int = 0           # >0: keep a trace every n steps (single runs / GUI)
    start_x: float = 0.0            # rear wheel centres' x at t = 0


@pytree_dataclass
class Env:
    """One environment of a batch: chassis params, ground model, terrain, gravity, slip (pull mode), q0."""

    params: object
    ground: object
    terrain: object
    gravity: jnp.ndarray
    slip: jnp.ndarray
    q0: jnp.ndarray


def initial_pose(cfg, layout, terrain_height: float, rear_x: float, depth: float = 0.0) -> np.ndarray:
    return families.family(cfg.family).flat_qpos(cfg, layout, ground_z=terrain_height, rear_x=rear_x, depth=depth)


@functools.lru_cache(maxsize=32)
def make_kernel(cfg0, settings: DriveSettings):
    """Compile-ready batched kernel for chassis structure ``cfg0``; returns (run(envs), rover, mj_model)."""
    one, rover0, m = env_rollout(cfg0, settings)
    return jax.jit(jax.vmap(one)), rover0, m


@functools.lru_cache(maxsize=32)
def env_rollout(cfg0, settings: DriveSettings):
    """(one(env) -> (metrics, traces), rover, mj_model): the rollout of a single environment, to vmap and jit
    (:func:`make_kernel`) or to compose inside larger jitted programs (:mod:`rcast_jax.scenarios.arrays`).
    The model is built eagerly even when first asked for inside a trace (the cache must hold no tracers)."""
    with jax.ensure_compile_time_eval():
        return _env_rollout(cfg0, settings)


def _env_rollout(cfg0, settings: DriveSettings):
    s = settings
    rover0, m = build_rover(cfg0, s.dt)
    lay = rover0.layout
    n_steps = int(round(s.duration / s.dt))
    n_avg = int(round(s.average_time / s.dt))
    wq = jnp.asarray(lay.wheel_qpos)
    wd = jnp.asarray(lay.wheel_dof)
    rec = max(int(s.record_every), 0)
    kp_hold, kd_hold = hold_gains(cfg0)

    def one(env: Env):
        rover = with_params(rover0, cfg0, env.params)
        rover = rover.replace(mx=rover.mx.tree_replace({"opt.gravity": env.gravity}))
        r = rover.wheel_radius
        omega = s.rim_speed / r
        d0 = initial_data(rover, env.q0)
        theta0 = env.q0[wq]
        v_set = s.rim_speed * (1.0 - env.slip)
        wb = jnp.asarray(lay.wheel_body)

        # The scan carries the state alone (qpos, qvel) plus what the metrics read from the last step (wheel
        # centres, and body positions for traces): with contacts, constraints and actuator dynamics off and
        # the step split (sim.step), every other mjx.Data field is recomputed from qpos and qvel each step,
        # so the full Data need not travel through the loop (nor be copied by the freeze of a failed env).
        def body(carry, k):
            q_all, v_all, centre, xpos, acc, flag, up_min = carry
            d = d0.replace(qpos=q_all, qvel=v_all)
            t = k * s.dt
            q, v = q_all[wq], v_all[wd]
            tau = s.servo_kp * (theta0 + omega * t - q) + s.servo_kd * (omega - v)
            tau = jnp.clip(tau, -s.max_torque, s.max_torque)
            ctrl = actuator_controls(rover, d, tau, env.q0, kp_hold, kd_hold)
            extra = None
            f_pull = jnp.zeros(())
            if s.pull:
                x_set = env.q0[0] + v_set * t
                f_pull = s.pull_kp * (x_set - q_all[0]) + s.pull_kd * (v_set - v_all[0])
                extra = jnp.zeros(lay.nv, dtype=q_all.dtype).at[0].set(f_pull)
            d_new, out = step(rover, d, env.terrain, env.ground, ctrl, extra)
            w = out.wheel
            zaxis = d_new.xmat[lay.chassis_body][:, 2]
            nan = ~jnp.all(jnp.isfinite(d_new.qpos))
            deep = jnp.max(w.depth / r) > 0.8
            flip = zaxis[2] < 0.5
            code = jnp.where(nan, 1, jnp.where(deep, 2, jnp.where(flip, 3, 0)))
            flag = jnp.where(flag > 0, flag, code)
            keep = lambda a, b: jnp.where(flag > 0, a, b)  # noqa: E731  (freeze a failed env)
            new = (keep(q_all, d_new.qpos), keep(v_all, d_new.qvel), keep(centre, d_new.xpos[wb]),
                   keep(xpos, d_new.xpos) if rec else xpos)
            power = jnp.sum(jnp.abs(tau * v))
            vals = jnp.stack([v_all[0], jnp.mean(w.slip), jnp.mean(w.depth), power, -f_pull, jnp.ones(())])
            inside = k >= n_steps - n_avg
            acc = acc + jnp.where(inside & (flag == 0), vals, 0.0)
            trace = None
            if rec:
                trace = {"x": q_all[0], "z": q_all[2], "pitch": 2.0 * jnp.arctan2(q_all[5], q_all[3]),
                         "wheel_load_N": w.normal, "sinkage_m": w.depth, "slip": w.slip, "torque_Nm": tau,
                         "pull_N": -f_pull, "xpos": xpos}
            return new + (acc, flag, jnp.minimum(up_min, zaxis[2])), trace

        dt_ = d0.qpos.dtype
        carry = (d0.qpos, d0.qvel, d0.xpos[wb], d0.xpos if rec else jnp.zeros((), dt_), jnp.zeros(6, dtype=dt_),
                 jnp.asarray(0), jnp.asarray(1.0, dtype=dt_))
        if rec:
            def outer(c, k0):
                c, tr = jax.lax.scan(body, c, k0 + jnp.arange(rec))
                return c, jax.tree_util.tree_map(lambda x: x[-1], tr)
            carry, traces = jax.lax.scan(outer, carry, jnp.arange(0, n_steps, rec))
        else:
            carry, traces = jax.lax.scan(body, carry, jnp.arange(n_steps))
        q_fin, _, centre, _, acc, flag, up_min = carry
        mean = acc[:5] / jnp.maximum(acc[5], 1.0)
        out = {"speed_m_s": mean[0], "slip": mean[1], "sinkage_m": mean[2], "power_W": mean[3],
               "drawbar_pull_N": mean[4], "flag": flag, "final_x_m": q_fin[0], "final_z_m": q_fin[2],
               "rear_x_m": jnp.mean(centre[:, 0]), "up_min": up_min, "wheel_centres": centre}
        return out, traces

    return one, rover0, m


def stack_envs(envs: list[Env]) -> Env:
    """Stack per-environment pytrees on the host and send each leaf once (the per-variant path; sweeps build
    their batches from arrays instead, :mod:`rcast_jax.scenarios.arrays`)."""
    return jax.device_put(stack_host(envs))


def flag_names(codes) -> list:
    return [FLAGS[int(c)] for c in np.asarray(codes).reshape(-1)]


def gravity_vector(g: float, slope_rad: float = 0.0) -> np.ndarray:
    """Gravity on flat ground equivalent to an incline of ``slope_rad`` rising towards +x."""
    return np.array([-g * math.sin(slope_rad), 0.0, -g * math.cos(slope_rad)])


def run_sharded(run, envs: Env):
    """Run a batched kernel with its batch axis split over all local devices (jax.sharding); the batch is
    padded to a multiple of the device count and the padding is dropped from the results. One device: a
    plain call."""
    n_dev = jax.local_device_count()
    if n_dev == 1:
        return run(envs)
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    b = jax.tree_util.tree_leaves(envs)[0].shape[0]
    pad = (-b) % n_dev
    if pad:
        envs = jax.tree_util.tree_map(lambda x: jnp.concatenate([x, jnp.repeat(x[-1:], pad, axis=0)]), envs)
    mesh = Mesh(np.array(jax.local_devices()), ("batch",))
    sharding = NamedSharding(mesh, PartitionSpec("batch"))
    envs = jax.tree_util.tree_map(lambda x: jax.device_put(x, sharding), envs)
    out, traces = run(envs)
    trim = lambda x: x[:b]  # noqa: E731
    return jax.tree_util.tree_map(trim, out), (None if traces is None else jax.tree_util.tree_map(trim, traces))
