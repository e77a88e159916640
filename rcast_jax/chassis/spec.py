"""Family-independent body table -> MJCF text.

A chassis family describes its multibody tree as a list of :class:`BodySpec` (values may be floats or
jax arrays). :func:`to_mjcf` writes MJCF from it; :mod:`rcast_jax.chassis.model` builds the same
fields in JAX for batching and gradients, so there is one source of truth for the geometry.

MuJoCo's own collision is off: every geom is visual only (contype = conaffinity = 0) and contacts are
disabled; wheel-ground forces come from :mod:`rcast_jax.contact`.
"""
from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

JOINT_ROLES = ("free", "suspension", "spin", "steer", "walk")
# Position-hold servo of actuated walking and steering joints [N m/rad], [N m s/rad]: the one default of every
# family with such joints (a config's [suspension] servo_kp / servo_kd override it; rcast_jax.sim.control).
HOLD_KP = 2000.0
HOLD_KD = 20.0


@dataclasses.dataclass(frozen=True)
class JointSpec:
    """A joint connecting a body to its parent.

    Attributes:
      name: joint name.
      kind: 'free' or 'hinge'.
      axis: (3,) hinge axis in the body frame.
      role: one of JOINT_ROLES (which controller or coupling acts on it).
      damping: viscous damping [N m s/rad].
      armature: added rotor inertia [kg m^2].
      stiffness: passive torsion spring about the zero angle [N m/rad].
      locked: welded in place (a locked variant); such a joint is not written to the MJCF.
    """

    name: str
    kind: str = "hinge"
    axis: tuple = (0.0, 1.0, 0.0)
    role: str = "suspension"
    damping: float = 0.0
    armature: float = 0.0
    stiffness: float = 0.0
    locked: bool = False


@dataclasses.dataclass(frozen=True)
class GeomSpec:
    """Visual geometry (never collides)."""

    kind: str  # 'cylinder_y' | 'capsule' | 'box'
    size: tuple
    pos: tuple = (0.0, 0.0, 0.0)
    fromto: tuple | None = None
    rgba: str = "0.6 0.6 0.6 1"


@dataclasses.dataclass(frozen=True)
class BodySpec:
    """One rigid body of the chassis tree (rover frame: x forward, y left, z up).

    Attributes:
      name: body name; ``parent`` is the parent body name ('world' for the root).
      pos: (3,) body frame origin in the parent frame [m] (joint anchors sit at the origin).
      mass: [kg]; com: (3,) centre of mass in the body frame [m]; inertia: (3,) principal moments
        about the centre of mass, aligned with the body axes [kg m^2].
      joint: the joint to the parent (None: welded).
      wheel: index into the wheel list if this body is a wheel, else -1.
    """

    name: str
    parent: str
    pos: tuple
    mass: float
    com: tuple
    inertia: tuple
    joint: JointSpec | None = None
    geoms: tuple = ()
    wheel: int = -1


def _f(x) -> str:
    return " ".join(repr(float(v)) for v in np.atleast_1d(np.asarray(x, dtype=float)))


def to_mjcf(name: str, bodies: Sequence[BodySpec], *, gravity: float, timestep: float,
            motors: Sequence[str] = ()) -> str:
    """MJCF for the body table. ``motors``: joint names that get a torque motor (ctrl = torque [N m])."""
    children: dict[str, list[BodySpec]] = {}
    for b in bodies:
        children.setdefault(b.parent, []).append(b)

    lines: list[str] = []

    def emit(b: BodySpec, indent: int):
        pad = "  " * indent
        lines.append(f'{pad}<body name="{b.name}" pos="{_f(b.pos)}">')
        lines.append(f'{pad}  <inertial pos="{_f(b.com)}" mass="{float(b.mass)!r}" diaginertia="{_f(b.inertia)}"/>')
        j = b.joint
        if j is not None and not j.locked:
            if j.kind == "free":
                lines.append(f'{pad}  <freejoint name="{j.name}"/>')
            else:
                lines.append(
                    f'{pad}  <joint name="{j.name}" type="hinge" axis="{_f(j.axis)}" '
                    f'damping="{j.damping!r}" armature="{j.armature!r}" stiffness="{j.stiffness!r}"/>')
        for g in b.geoms:
            common = f'contype="0" conaffinity="0" group="1" rgba="{g.rgba}"'
            if g.kind == "cylinder_y":
                r, half_w = g.size
                lines.append(f'{pad}  <geom type="cylinder" size="{r:.6g} {half_w:.6g}" '
                             f'quat="0.7071068 0.7071068 0 0" pos="{_f(g.pos)}" {common}/>')
            elif g.kind == "capsule":
                lines.append(f'{pad}  <geom type="capsule" size="{g.size[0]:.6g}" fromto="{_f(g.fromto)}" {common}/>')
            elif g.kind == "box":
                lines.append(f'{pad}  <geom type="box" size="{_f(g.size)}" pos="{_f(g.pos)}" {common}/>')
            else:  # pragma: no cover - programming error
                raise ValueError(f"unknown geom kind {g.kind}")
        for c in children.get(b.name, []):
            emit(c, indent + 1)
        lines.append(f"{pad}</body>")

    for root in children.get("world", []):
        emit(root, 2)

    acts = "\n".join(f'    <motor name="motor_{j}" joint="{j}" gear="1"/>' for j in motors)
    return f"""<mujoco model="{name}">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{timestep:.10g}" gravity="0 0 {-gravity:.10g}" integrator="Euler">
    <flag contact="disable"/>
  </option>
  <worldbody>
{chr(10).join(lines)}
  </worldbody>
  <actuator>
{acts}
  </actuator>
</mujoco>
"""
