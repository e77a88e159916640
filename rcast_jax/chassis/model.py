"""Chassis config -> MJCF -> mujoco.MjModel -> mjx.Model, and the same fields rebuilt in JAX.

:func:`build_rover` compiles a config once (its topology). :func:`with_params` writes every
parameter-dependent model field (body positions, masses, inertias, centres of mass, subtree masses,
wheel radius and width) from a :class:`~rcast_jax.chassis.rocker_bogie.RockerBogieParams` in JAX, so a
batch of chassis variants shares one compiled program and gradients flow to the design parameters.
MuJoCo precomputes derived quantities at compile time; they are recomputed here, never left stale
(MJX notes, "Derived quantities are NOT recomputed").
"""
from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import mujoco
from rcast_jax.core.mjx_import import put_model

from rcast_jax.chassis import families
from rcast_jax.chassis.spec import to_mjcf
from rcast_jax.core.pytree import pytree_dataclass, static_field

DEFAULT_TIMESTEP = 2.0e-4  # [s] scenarios override; stiff penalty contact needs a small explicit step


@dataclasses.dataclass(frozen=True)
class Layout:
    """Index layout of a compiled rover (static, hashable)."""

    family: str
    name: str
    body_names: tuple[str, ...]
    wheel_names: tuple[str, ...]
    wheel_body: tuple[int, ...]
    wheel_dof: tuple[int, ...]
    wheel_qpos: tuple[int, ...]
    wheel_actuator: tuple[int, ...]
    diff_dofs: tuple[tuple[int, int], ...]
    diff_qpos: tuple[tuple[int, int], ...]
    suspension_dofs: tuple[int, ...]
    suspension_qpos: tuple[int, ...]
    suspension_names: tuple[str, ...]
    steer_dofs: tuple[int, ...] = ()
    steer_qpos: tuple[int, ...] = ()
    steer_actuator: tuple[int, ...] = ()
    walk_dofs: tuple[int, ...] = ()
    walk_qpos: tuple[int, ...] = ()
    walk_actuator: tuple[int, ...] = ()
    chassis_body: int = 1
    nq: int = 0
    nv: int = 0
    nu: int = 0
    nbody: int = 0

    @property
    def n_wheels(self) -> int:
        return len(self.wheel_body)


@pytree_dataclass
class Rover:
    """A compiled rover: the mjx.Model plus the per-variant data our own force code needs.

    Attributes:
      mx: the mjx.Model (its jax.Array fields may carry a leading batch axis for variants).
      wheel_radius: (W,) [m]; wheel_width: (W,) [m].
      diff_stiffness: differential penalty stiffness [N m/rad]; diff_damping [N m s/rad].
      layout: static index layout.
    """

    mx: Any
    wheel_radius: jnp.ndarray
    wheel_width: jnp.ndarray
    diff_stiffness: jnp.ndarray
    diff_damping: jnp.ndarray
    layout: Layout = static_field()


def mjcf(cfg, timestep: float = DEFAULT_TIMESTEP) -> str:
    fam = families.family(cfg.family)
    return to_mjcf(cfg.name, fam.body_table(cfg), gravity=cfg.gravity, timestep=timestep,
                   motors=fam.motor_joints(cfg))


def mj_model(cfg, timestep: float = DEFAULT_TIMESTEP) -> mujoco.MjModel:
    """Compile the config with C MuJoCo."""
    return mujoco.MjModel.from_xml_string(mjcf(cfg, timestep))


def _layout(cfg, m: mujoco.MjModel) -> Layout:
    fam = families.family(cfg.family)
    body_names = tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(m.nbody))
    wheel_names = fam.wheel_names(cfg)

    def jid(name):
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        if i < 0:
            raise KeyError(name)
        return i

    def aid(name):
        return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    wb = tuple(body_names.index(f"wheel_{w}") for w in wheel_names)
    spin = [jid(f"spin_{w}") for w in wheel_names]
    pairs = tuple((int(m.jnt_dofadr[jid(a)]), int(m.jnt_dofadr[jid(b)])) for a, b in fam.differential_pairs(cfg))
    pairs_q = tuple((int(m.jnt_qposadr[jid(a)]), int(m.jnt_qposadr[jid(b)])) for a, b in fam.differential_pairs(cfg))
    joints_by_role = fam.joint_roles(cfg)
    susp = [n for n in joints_by_role.get("suspension", ()) if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) >= 0]
    steer = [n for n in joints_by_role.get("steer", ()) if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) >= 0]
    walk = [n for n in joints_by_role.get("walk", ()) if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) >= 0]
    dof = lambda names: tuple(int(m.jnt_dofadr[jid(n)]) for n in names)  # noqa: E731
    qadr = lambda names: tuple(int(m.jnt_qposadr[jid(n)]) for n in names)  # noqa: E731
    act = lambda names: tuple(aid(f"motor_{n}") for n in names)  # noqa: E731
    return Layout(
        family=cfg.family, name=cfg.name, body_names=body_names, wheel_names=wheel_names, wheel_body=wb,
        wheel_dof=tuple(int(m.jnt_dofadr[j]) for j in spin), wheel_qpos=tuple(int(m.jnt_qposadr[j]) for j in spin),
        wheel_actuator=tuple(aid(f"motor_spin_{w}") for w in wheel_names), diff_dofs=pairs, diff_qpos=pairs_q,
        suspension_dofs=dof(susp), suspension_qpos=qadr(susp), suspension_names=tuple(susp),
        steer_dofs=dof(steer), steer_qpos=qadr(steer), steer_actuator=act(steer),
        walk_dofs=dof(walk), walk_qpos=qadr(walk), walk_actuator=act(walk),
        chassis_body=body_names.index("chassis"), nq=m.nq, nv=m.nv, nu=m.nu, nbody=m.nbody,
    )


def build_rover(cfg, timestep: float = DEFAULT_TIMESTEP) -> tuple[Rover, mujoco.MjModel]:
    """Compile ``cfg``; returns the :class:`Rover` (mjx) and the C ``MjModel`` it came from."""
    m = mj_model(cfg, timestep)
    mx = put_model(m)
    layout = _layout(cfg, m)
    p = cfg.params()
    rover = Rover(mx=mx, wheel_radius=jnp.full(layout.n_wheels, p.wheel_radius),
                  wheel_width=jnp.full(layout.n_wheels, p.wheel_width),
                  diff_stiffness=jnp.asarray(cfg.differential_stiffness, dtype=float),
                  diff_damping=jnp.asarray(cfg.differential_damping, dtype=float), layout=layout)
    return with_params(rover, cfg, p), m


def model_fields(cfg, params) -> dict[str, jnp.ndarray]:
    """Parameter-dependent mjx.Model fields, computed in JAX from ``params`` (no batch axis)."""
    fam = families.family(cfg.family)
    bodies = fam.body_table(cfg, params)
    names = ["world"] + [b.name for b in bodies]
    dtype = jnp.asarray(params.wheel_radius).dtype
    z3 = jnp.zeros(3, dtype)
    pos = jnp.stack([z3] + [jnp.asarray(b.pos, dtype) for b in bodies])
    mass = jnp.stack([jnp.zeros((), dtype)] + [jnp.asarray(b.mass, dtype) for b in bodies])
    ipos = jnp.stack([z3] + [jnp.asarray(b.com, dtype) for b in bodies])
    inert = jnp.stack([z3] + [jnp.asarray(b.inertia, dtype) for b in bodies])
    parent = [-1] + [names.index(b.parent) for b in bodies]
    # subtree masses: bodies are in depth-first order, so accumulate children into parents backwards
    sub = [mass[i] for i in range(len(names))]
    for i in range(len(names) - 1, 0, -1):
        sub[parent[i]] = sub[parent[i]] + sub[i]
    return {"body_pos": pos, "body_mass": mass, "body_ipos": ipos, "body_inertia": inert,
            "body_subtreemass": jnp.stack(sub)}


def with_params(rover: Rover, cfg, params) -> Rover:
    """Rover whose model fields follow ``params`` (differentiable; vmap over params for variants)."""
    fields = model_fields(cfg, params)
    mx = rover.mx.tree_replace(fields)
    n = rover.layout.n_wheels
    return rover.replace(
        mx=mx,
        wheel_radius=jnp.broadcast_to(params.wheel_radius, (n,)) * jnp.ones(n),
        wheel_width=jnp.broadcast_to(params.wheel_width, (n,)) * jnp.ones(n),
        # families without a differential carry no such parameter (the coupling list is empty anyway)
        diff_stiffness=jnp.asarray(getattr(params, "differential_stiffness", 0.0)),
        diff_damping=jnp.asarray(getattr(params, "differential_damping", 0.0)),
    )


def variant_axes(rover: Rover):
    """``in_axes`` tree for vmapping over a batch of :func:`with_params` variants."""
    mx_axes = jax.tree_util.tree_map(lambda _: None, rover.mx)
    mx_axes = mx_axes.tree_replace({k: 0 for k in ("body_pos", "body_mass", "body_ipos", "body_inertia",
                                                    "body_subtreemass")})
    return Rover(mx=mx_axes, wheel_radius=0, wheel_width=0, diff_stiffness=0, diff_damping=0,
                 layout=rover.layout)
