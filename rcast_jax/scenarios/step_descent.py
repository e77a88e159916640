"""Dynamic step descent with a PID controller on mu (RCAST paper, section 3, Figs. 3 and 5).

The full 3-D MJX rover (both sides) starts at rest with all six wheels on the upper level of a step
of height d (edge at x = 0, upper level at x >= 0) and backs towards -x. The rear wheels' target height
z* (bottom of the rear wheels above the lower level) is stepped down through set points in (0, d).
A PID controller on the rear-wheel height error e = z* - z sets one friction coefficient mu for all
wheels, whose ground force is the rigid penalty contact with the fixed-direction law F = mu N
(tangent oriented towards +x, i.e. holding the rover on the step). Wheels are held by their motors
(position servos, no spin). At each set point the controller is given time to settle, then mu is
averaged over the last ``average_time`` seconds: the mu that keeps the rover in static equilibrium.

The controller is written for one rover and vmapped (a batch of one here): the descent is the
paper's single sequential staircase. Larger set-point jumps (e.g. interleaving the staircase over
several batched rovers) launch the rover off the corner, so the batch axis is kept for variants.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from rcast_jax import terrain as terrain_lib
from rcast_jax.analysis import quasistatic
from rcast_jax.chassis import build_rover
from rcast_jax.chassis import families
from rcast_jax.contact import FixedDirection, RigidPenalty
from rcast_jax.core.pytree import pytree_dataclass
from rcast_jax.sim import initial_data, step, wheel_pd_torque, wheel_states
from rcast_jax.sim.control import actuator_controls, hold_gains


@dataclasses.dataclass(frozen=True)
class StepDescentSettings:
    """Settings of the dynamic step descent (SI units).

    Penalty stiffness 2e6 N/m keeps the static penetration below 0.1 mm (N <= 200 N), so it does not
    distort the geometry; dt = 2e-4 s resolves the stiffest mode (a 1.5 kg wheel on 2e6 N/m: omega dt
    = 0.23).
    """

    step_height: float = 0.30
    n_points: int = 29
    dt: float = 2.0e-4
    ramp_time: float = 0.3
    ramp_speed: float = 0.033  # [m/s] fastest set-point ramp (0.01 m in 0.3 s)
    settle_time: float = 2.0
    average_time: float = 0.5
    initial_time: float = 0.5
    stiffness: float = 2.0e6
    damping: float = 2.0e3
    kp: float = 100.0       # [1/m]       PID on e = z* - z (gains chosen by a stability sweep, NOTES in
    ki: float = 300.0       # [1/(m s)]   results/validation/README.md); they change only how fast mu
    kd: float = 5.0         # [s/m]       settles, never the settled value
    kv: float = 0.0         # [s/m] damping on the chassis forward speed (zero at rest: no effect on mu)
    mu_limit: float = 2.0
    lateral_mu: float = 0.5  # side-slip resistance of the braked wheels (no effect on planar statics)
    wheel_kp: float = 500.0  # [N m/rad] wheel hold servo
    wheel_kd: float = 5.0    # [N m s/rad]
    start_x: float = 0.005   # [m] rear wheel centres this far onto the upper level at t = 0

    def setpoints(self) -> np.ndarray:
        """Descending set points strictly inside (0, d)."""
        k = np.arange(1, self.n_points + 1)
        return self.step_height * (1.0 - k / (self.n_points + 1))


@dataclasses.dataclass(frozen=True)
class StepDescentResult:
    z: np.ndarray                # set points [m]
    mu_dynamic: np.ndarray       # averaged PID mu at each set point
    mu_dynamic_std: np.ndarray   # std of mu over the averaging window
    z_measured: np.ndarray       # mean measured rear-wheel height over the window [m]
    mu_quasistatic: np.ndarray   # quasi-static mu at the set point z
    mu_quasistatic_measured: np.ndarray  # quasi-static mu at the measured z
    max_depth: np.ndarray        # largest penalty penetration over the window [m]
    settings: StepDescentSettings
    frames: np.ndarray | None = None  # (n_points, nbody, 3) body positions at the end of each set point [m]


@pytree_dataclass
class _Lane:
    d: object
    integral: jnp.ndarray
    mu: jnp.ndarray


@functools.lru_cache(maxsize=16)
def make_runner(cfg, s: StepDescentSettings):
    """Compile the per-set-point advance function; returns (init_lane, advance)."""
    rover, _ = build_rover(cfg, timestep=s.dt)
    terr = terrain_lib.step(s.step_height, edge_x=0.0, upper="+x")
    r = cfg.wheel_radius
    q0 = families.family(cfg.family).flat_qpos(cfg, rover.layout, ground_z=s.step_height, rear_x=s.start_x, depth=0.0)
    hold = jnp.asarray(q0[list(rover.layout.wheel_qpos)])
    # ramp between set points no faster than ramp_speed (large jumps launch the rover off the corner)
    ramp_time = max(s.ramp_time, (s.step_height / (s.n_points + 1)) / s.ramp_speed)
    n_ramp = int(round(ramp_time / s.dt))
    n_total = int(round((ramp_time + s.settle_time) / s.dt))
    n_avg = int(round(s.average_time / s.dt))
    rear = jnp.asarray([i for i, n in enumerate(rover.layout.wheel_names) if n.startswith("rear")])

    def lane_step(lane: _Lane, z_target, dz_target):
        d = lane.d
        ground = RigidPenalty(stiffness=s.stiffness, damping=s.damping,
                              tangential=FixedDirection(mu=lane.mu, direction=jnp.array([1.0, 0.0, 0.0]),
                                                        lateral_mu=s.lateral_mu))
        tau = wheel_pd_torque(rover, d, hold, 0.0, s.wheel_kp, s.wheel_kd)
        ctrl = actuator_controls(rover, d, tau, q0, *hold_gains(cfg))
        d, out = step(rover, d, terr, ground, ctrl)
        # controller on the rear wheels' height (kinematics of the state the forces were computed on)
        ws = wheel_states(rover, d)
        z = jnp.mean(ws.center[rear, 2]) - r
        zdot = jnp.mean(ws.vel[rear, 2])
        e = z_target - z
        de = dz_target - zdot
        vx = d.qvel[0]
        raw = s.kp * e + s.ki * lane.integral + s.kd * de - s.kv * vx
        # anti-windup: integrate only while unsaturated or when the error drives back inside
        sat = jnp.abs(raw) >= s.mu_limit
        grow = jnp.sign(e) == jnp.sign(raw)
        integral = jnp.where(sat & grow, lane.integral, lane.integral + e * s.dt)
        mu = jnp.clip(s.kp * e + s.ki * integral + s.kd * de - s.kv * vx, -s.mu_limit, s.mu_limit)
        return _Lane(d=d, integral=integral, mu=mu), (mu, z, jnp.max(out.wheel.depth))

    def advance(lane: _Lane, z_from, z_to):
        k = jnp.arange(n_total)
        frac = jnp.clip(k / max(n_ramp, 1), 0.0, 1.0)
        smooth = 0.5 - 0.5 * jnp.cos(math.pi * frac)
        zt = z_from + (z_to - z_from) * smooth
        dzt = jnp.where(k < n_ramp, (z_to - z_from) * 0.5 * math.pi * jnp.sin(math.pi * frac) / ramp_time, 0.0)

        def body(ln, x):
            return lane_step(ln, x[0], x[1])

        lane, (mu, z, depth) = jax.lax.scan(body, lane, (zt, dzt))
        w = slice(n_total - n_avg, n_total)
        return lane, (jnp.mean(mu[w]), jnp.std(mu[w]), jnp.mean(z[w]), jnp.max(depth[w]))

    def init_lane():
        d = initial_data(rover, q0)
        return _Lane(d=d, integral=jnp.zeros(()), mu=jnp.zeros(()))

    def settle_initial(lane: _Lane):
        n = int(round(s.initial_time / s.dt))

        def body(ln, _):
            return lane_step(ln, jnp.asarray(s.step_height), 0.0)[0].replace(integral=jnp.zeros(()), mu=jnp.zeros(())), None

        lane, _ = jax.lax.scan(body, lane, None, length=n)
        return lane

    batched = jax.jit(jax.vmap(advance))
    settle = jax.jit(jax.vmap(settle_initial))
    return init_lane, settle, batched, rover


def run(cfg, settings: StepDescentSettings = StepDescentSettings(),
        progress: Callable[[int, int], None] | None = None) -> StepDescentResult:
    """Run the dynamic descent and the quasi-static analysis at the same set points."""
    s = settings
    zs = s.setpoints()
    init_lane, settle, advance, _ = make_runner(cfg, s)
    lanes = settle(jax.vmap(lambda _: init_lane())(jnp.arange(1)))
    prev = s.step_height
    stats = np.full((len(zs), 4), np.nan)
    frames = []
    for i, z in enumerate(zs):
        lanes, out = advance(lanes, jnp.array([prev]), jnp.array([z]))
        stats[i] = [float(np.asarray(o)[0]) for o in out]
        frames.append(np.asarray(lanes.d.xpos[0]))
        prev = z
        if progress is not None:
            progress(i + 1, len(zs))
    mu_d, mu_sd, z_m, depth = stats.T
    qcfg = families.family(cfg.family).quasistatic_config(cfg)
    mu_qs = quasistatic.step_descent_curve(qcfg, zs, s.step_height)
    mu_qs_m = np.array([_qs_or_nan(qcfg, z, s.step_height) for z in z_m])
    return StepDescentResult(z=zs, mu_dynamic=mu_d, mu_dynamic_std=mu_sd, z_measured=z_m, mu_quasistatic=mu_qs,
                             mu_quasistatic_measured=mu_qs_m, max_depth=depth, settings=s, frames=np.stack(frames))


def _qs_or_nan(cfg, z, d):
    try:
        return quasistatic.step_descent_curve(cfg, [z], d)[0]
    except ValueError:
        return float("nan")
