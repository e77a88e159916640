"""Single-wheel testbed (the MIT Wheel-Terrain Characterization Testbed of the RCAST paper, section 3).

A carriage moves horizontally at a controlled speed v and vertically freely under a dead-weight load W;
the wheel is driven at a controlled angular speed omega. The slip follows from the two set speeds:
driving s = 1 - v/(r omega)  ->  omega = v / (r (1 - s));  skidding s = r omega / v - 1  ->  omega = v (1 + s) / r.
The testbed records drawbar pull, vertical force, torque and sinkage; the steady state is the mean over
the last ``average_time`` seconds; several trials per slip give 95 % confidence intervals. Trials differ
by the soil preparation: each trial scales k_phi, cohesion and friction angle by (1 + variability * e),
e ~ N(0, 1) seeded, the same in both evaluation paths.

Two paths, same force function:
* ``steady``: the sinkage from the vertical load balance (implicit-differentiable solve);
* ``dynamic``: an MJX rig (slide x, slide z, wheel hinge), the wheel-soil force applied to the wheel
  body every step, sinkage from the wheel's height above the soil (it starts touching the surface).
Every slip x wheel x soil x trial of a run goes through one compiled, batched (vmapped) call.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Callable, Sequence

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from rcast_jax.core.mjx_import import put_model

from rcast_jax import terrain as terrain_lib
from rcast_jax.chassis.model import Layout, Rover
from rcast_jax.contact.soil import SoilContact
from rcast_jax.core.pytree import pytree_dataclass, stack_host
from rcast_jax.sim.step import initial_data, step
from rcast_jax.terramechanics import ModelSpec, Soil, Wheel, steady_state
from rcast_jax.wheeldata import WheelDataset

CARRIAGE_X_MASS = 20.0  # [kg] horizontal carriage (position servo)
CARRIAGE_Z_MASS = 2.0   # [kg] vertical carriage; the rest of the load W is an applied dead-weight force
WHEEL_MASS = 1.0        # [kg]
WHEEL_ARMATURE = 0.05   # [kg m^2] motor and gearbox inertia reflected to the wheel
SERVO_X = (2.0e5, 2.0 * math.sqrt(2.0e5 * (CARRIAGE_X_MASS + CARRIAGE_Z_MASS + WHEEL_MASS)))  # (kp, kd)
SERVO_SPIN = (200.0, 2.0 * math.sqrt(200.0 * (WHEEL_ARMATURE + 0.005)))


@dataclasses.dataclass(frozen=True)
class TestbedSettings:
    """Testbed protocol (SI). ``dt`` resolves the sinkage mode (omega_z dt ~ 0.03 for the library soils)."""

    speed: float = 0.05            # carriage speed v [m/s]
    duration: float = 4.0          # [s]
    average_time: float = 2.0      # steady state = mean of the last 2 s (paper)
    dt: float = 1.0e-3             # [s]
    trials: int = 3
    variability: float = 0.03      # relative std of k_phi, cohesion, friction angle between trials
    seed: int = 0
    soil_damping: float = 200.0    # sinkage-rate damping c_v [N s/m] (dynamic path only)
    chunks: int = 10               # progress updates per run


@pytree_dataclass
class Case:
    """One testbed run (a batch of them is vmapped): soil, wheel, load W [N], slip s."""

    soil: Soil
    wheel: Wheel
    load: jnp.ndarray
    slip: jnp.ndarray


def spin_rate(v, r, slip):
    """omega [rad/s] that gives ``slip`` at carriage speed v (driving / skidding definitions)."""
    return jnp.where(slip >= 0.0, v / (r * jnp.maximum(1.0 - slip, 1e-6)), v * (1.0 + slip) / r)


@dataclasses.dataclass(frozen=True)
class CaseLabels:
    """Which inputs each case of a batch came from (arrays over the cases, host side)."""

    soil: np.ndarray      # index into the soils
    wheel: np.ndarray     # index into the wheels
    load: np.ndarray      # [N]
    slip: np.ndarray      # [-]
    trial: np.ndarray     # trial number

    def __len__(self) -> int:
        return len(self.soil)


def make_cases(soils: Sequence[Soil], wheels: Sequence[Wheel], loads, slips, settings: TestbedSettings):
    """Cartesian product soils x wheels x loads x slips x trials as one batched :class:`Case` plus
    :class:`CaseLabels`, built as arrays (no Python loop over cases; one transfer per leaf).

    Order: soil, then wheel, load, slip, trial (the last varies fastest). The per-trial soil scatter is
    ``rng.standard_normal((n_cases, 3)) * variability`` (k_phi, cohesion, friction angle), the same stream
    as one draw of 3 per case in that order."""
    loads = np.asarray(loads, dtype=float).reshape(-1)
    slips = np.asarray(slips, dtype=float).reshape(-1)
    shape = (len(soils), len(wheels), len(loads), len(slips), settings.trials)
    idx = [a.reshape(-1) for a in np.meshgrid(*[np.arange(k) for k in shape], indexing="ij")]
    si, wi, li, pi, ti = idx
    e = np.random.default_rng(settings.seed).standard_normal((len(si), 3)) * settings.variability
    soil_tab = stack_host([sl.replace(name="soil") for sl in soils], dtype=float)
    wheel_tab = stack_host(list(wheels), dtype=float)
    soil_b = jax.tree_util.tree_map(lambda x: x[si], soil_tab)
    soil_b = soil_b.set(k_phi=soil_b.k_phi * (1 + e[:, 0]), cohesion=soil_b.cohesion * (1 + e[:, 1]),
                        friction_angle_deg=soil_b.friction_angle_deg * (1 + e[:, 2]))
    batch = Case(soil=soil_b, wheel=jax.tree_util.tree_map(lambda x: x[wi], wheel_tab), load=loads[li], slip=slips[pi])
    dtype = np.dtype(jnp.asarray(0.0).dtype)
    batch = jax.device_put(jax.tree_util.tree_map(lambda x: np.asarray(x, dtype=dtype), batch))
    return batch, CaseLabels(soil=si, wheel=wi, load=loads[li], slip=slips[pi], trial=ti)


def run_steady(cases: Case, spec: ModelSpec):
    """Steady-state path for a batch of cases: dict of arrays (B,)."""
    return _steady_program(spec)(cases)


@functools.lru_cache(maxsize=32)
def _steady_program(spec: ModelSpec):
    """The jitted steady-state batch of ``spec``, built once (a second run of the same shapes compiles nothing)."""
    def one(c: Case):
        f = steady_state(c.soil, c.wheel, c.load, c.slip, 0.0, spec)
        return {"drawbar_pull_N": f.drawbar_pull, "torque_Nm": f.torque, "sinkage_m": f.sinkage,
                "vertical_force_N": f.vertical_force, "slip_measured": c.slip}
    return jax.jit(jax.vmap(one))


def _rig_mjcf(dt: float) -> str:
    return f"""<mujoco model="single_wheel_testbed">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{dt!r}" gravity="0 0 -9.81" integrator="Euler"><flag contact="disable"/></option>
  <worldbody>
    <body name="carriage_x">
      <inertial pos="0 0 0" mass="{CARRIAGE_X_MASS}" diaginertia="1 1 1"/>
      <joint name="x" type="slide" axis="1 0 0"/>
      <body name="carriage_z">
        <inertial pos="0 0 0" mass="{CARRIAGE_Z_MASS}" diaginertia="0.1 0.1 0.1"/>
        <joint name="z" type="slide" axis="0 0 1"/>
        <body name="wheel_test">
          <inertial pos="0 0 0" mass="{WHEEL_MASS}" diaginertia="0.005 0.005 0.005"/>
          <joint name="spin_test" type="hinge" axis="0 1 0" armature="{WHEEL_ARMATURE}"/>
          <geom type="cylinder" size="0.1 0.025" quat="0.7071068 0.7071068 0 0" contype="0" conaffinity="0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor_x" joint="x" gear="1"/>
    <motor name="motor_spin_test" joint="spin_test" gear="1"/>
  </actuator>
</mujoco>"""


def rig(dt: float) -> tuple[Rover, mujoco.MjModel]:
    """The testbed rig as a one-wheel :class:`Rover` (wheel radius/width filled per case)."""
    m = mujoco.MjModel.from_xml_string(_rig_mjcf(dt))
    names = tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(m.nbody))
    jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
    layout = Layout(family="testbed", name="single_wheel_testbed", body_names=names, wheel_names=("test",),
                    wheel_body=(names.index("wheel_test"),), wheel_dof=(int(m.jnt_dofadr[jid("spin_test")]),),
                    wheel_qpos=(int(m.jnt_qposadr[jid("spin_test")]),), wheel_actuator=(1,), diff_dofs=(),
                    diff_qpos=(), suspension_dofs=(), suspension_qpos=(), suspension_names=(),
                    chassis_body=names.index("carriage_x"), nq=m.nq, nv=m.nv, nu=m.nu, nbody=m.nbody)
    rover = Rover(mx=put_model(m), wheel_radius=jnp.ones(1), wheel_width=jnp.ones(1),
                  diff_stiffness=jnp.asarray(0.0), diff_damping=jnp.asarray(0.0), layout=layout)
    return rover, m


def _rig_program(spec: ModelSpec, settings: TestbedSettings):
    """(init(case) -> carry, advance(carry, case, k0, n) -> carry, finish(carry) -> means (5,)) of the rig."""
    s = settings
    base, m = rig(s.dt)
    n_steps = int(round(s.duration / s.dt))
    n_avg = int(round(s.average_time / s.dt))
    terr = terrain_lib.flat(0.0)
    g = 9.81
    m_free = CARRIAGE_Z_MASS + WHEEL_MASS
    z_dof = 1

    def init(c: Case):
        q = jnp.zeros(m.nq).at[1].set(c.wheel.radius)  # wheel centre at z = r: touching the surface
        # carriage and wheel already at their set speeds (the rig is brought up to speed before recording)
        qd = jnp.zeros(m.nv).at[0].set(s.speed).at[2].set(spin_rate(s.speed, c.wheel.radius, c.slip))
        d = initial_data(base, q, qd)
        return d, jnp.zeros(6, dtype=d.qpos.dtype)

    def advance(carry, c: Case, k0, n: int, checkpoint: bool = False):
        rover = base.replace(wheel_radius=c.wheel.radius[None], wheel_width=c.wheel.width[None])
        ground = SoilContact(soil=c.soil, wheel=c.wheel, damping=jnp.asarray(s.soil_damping), spec=spec)
        omega = spin_rate(s.speed, c.wheel.radius, c.slip)
        extra = jnp.zeros(m.nv).at[z_dof].set(-(c.load - m_free * g))  # dead weight beyond the rig's own mass

        def body(carry, k):
            d, acc = carry
            t = k * s.dt
            # critically damped position servos (poles at -93 rad/s and -60 rad/s): the speed set points hold
            # to ~1e-9 after the 2 s settling, so the measured slip equals the commanded one
            f_x = SERVO_X[0] * (s.speed * t - d.qpos[0]) + SERVO_X[1] * (s.speed - d.qvel[0])
            tau = SERVO_SPIN[0] * (omega * t - d.qpos[2]) + SERVO_SPIN[1] * (omega - d.qvel[2])
            d, out = step(rover, d, terr, ground, jnp.stack([f_x, tau]), extra)
            w = out.wheel
            rec = jnp.stack([w.force[0, 0], w.force[0, 2], -w.torque[0, 1], w.depth[0], w.slip[0], jnp.ones(())])
            inside = (k >= n_steps - n_avg) & (k < n_steps)
            return (d, acc + jnp.where(inside, rec, 0.0)), None

        if checkpoint:
            body = jax.checkpoint(body)
        return jax.lax.scan(body, carry, k0 + jnp.arange(n))[0]

    def finish(carry):
        acc = carry[1]
        return acc[:5] / acc[5]

    return init, advance, finish, n_steps


def simulate_means(cases: Case, spec: ModelSpec, settings: TestbedSettings, checkpoint: bool = True):
    """Pure, differentiable dynamic testbed: (B, 5) window means of drawbar pull, vertical force, torque,
    sinkage and slip. ``jax.checkpoint`` on the step keeps reverse-mode memory per step to the carry."""
    init, advance, finish, n_steps = _rig_program(spec, settings)

    def one(c):
        return finish(advance(init(c), c, 0, n_steps, checkpoint))

    return jax.vmap(one)(cases)


def run_dynamic(cases: Case, spec: ModelSpec, settings: TestbedSettings,
                progress: Callable[[int, int], None] | None = None):
    """Dynamic MJX path for a batch of cases: dict of arrays (B,) (means over the averaging window)."""
    s = settings
    # the program does not depend on the trials' seed, count or scatter (those only make the cases)
    init_b, adv_b, finish = _dynamic_programs(spec, dataclasses.replace(s, seed=0, trials=1, variability=0.0))
    chunk = math.ceil(int(round(s.duration / s.dt)) / s.chunks)
    carry = init_b(cases)
    for i in range(s.chunks):
        carry = adv_b(carry, cases, i * chunk)
        if progress is not None:
            progress(i + 1, s.chunks)
    mean = np.asarray(jax.vmap(finish)(carry))
    return {"drawbar_pull_N": mean[:, 0], "vertical_force_N": mean[:, 1], "torque_Nm": mean[:, 2],
            "sinkage_m": mean[:, 3], "slip_measured": mean[:, 4]}


@functools.lru_cache(maxsize=32)
def _dynamic_programs(spec: ModelSpec, settings: TestbedSettings):
    """(init, advance one chunk, finish) of the dynamic rig, jitted once per (spec, settings)."""
    with jax.ensure_compile_time_eval():  # the rig model is built eagerly: the cache holds no tracers
        init, advance, finish, n_steps = _rig_program(spec, settings)
    chunk = math.ceil(n_steps / settings.chunks)
    init_b = jax.jit(jax.vmap(init))
    adv_b = jax.jit(jax.vmap(lambda cr, c, k0: advance(cr, c, k0, chunk), in_axes=(0, 0, None)))
    return init_b, adv_b, finish


def to_dataset(results: dict, labels: CaseLabels, soil_names: Sequence[str], wheel_ids: Sequence[str],
               wheels: Sequence[Wheel], mode: str, spec: ModelSpec) -> WheelDataset:
    """Rows in the standard single-wheel format (plus soil, mode, effects, tread and measured-slip columns)."""
    res = {k: np.asarray(v, dtype=float) for k, v in results.items()}
    wi = labels.wheel
    tread = lambda attr: np.array([float(getattr(w, attr)) for w in wheels])[wi]  # noqa: E731  (per wheel, not per case)
    n = len(labels)
    cols = {"wheel_id": np.asarray(list(wheel_ids), dtype=object)[wi], "radius_m": tread("radius"),
            "width_m": tread("width"), "grouser_count": tread("grouser_count"),
            "grouser_height_m": tread("grouser_height"), "vertical_load_N": labels.load, "slip": labels.slip,
            "trial": labels.trial.astype(int)}
    for k in ("drawbar_pull_N", "torque_Nm", "sinkage_m", "vertical_force_N", "slip_measured"):
        cols[k] = res[k]
    cols.update(soil=np.asarray(list(soil_names), dtype=object)[labels.soil], mode=np.full(n, mode, dtype=object),
                effects=np.full(n, "+".join(spec.effects) or "base", dtype=object),
                grouser_angle_deg=tread("grouser_angle_deg"),
                rim_profile=np.array([w.rim_profile for w in wheels], dtype=object)[wi])
    cols = {k: np.asarray(v) for k, v in cols.items()}
    return WheelDataset.from_columns(cols, source=f"rcast testbed ({mode})")


def run(soils: Sequence[Soil], soil_names: Sequence[str], wheels: Sequence[Wheel], wheel_ids: Sequence[str], loads,
        slips, mode: str = "steady", spec: ModelSpec = ModelSpec(), settings: TestbedSettings = TestbedSettings(),
        progress=None) -> WheelDataset:
    """Run the testbed (``mode`` 'steady' or 'dynamic') over the product of the inputs."""
    cases, labels = make_cases(soils, wheels, loads, slips, settings)
    if mode == "steady":
        res = run_steady(cases, spec)
        if progress is not None:
            progress(1, 1)
    elif mode == "dynamic":
        res = run_dynamic(cases, spec, settings, progress)
    else:
        raise ValueError(f"mode must be 'steady' or 'dynamic', not {mode!r}")
    return to_dataset(res, labels, soil_names, wheel_ids, wheels, mode, spec)
