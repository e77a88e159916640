"""Rocker-bogie chassis family: config (TOML), validation, body table and planar geometry.

Rover frame (SI): x forward, y left, z up; origin on the rocker pivot axis, mid-track. Each side has a
rocker hinged to the body about y at the origin, carrying the rear wheel and the bogie pivot B; the
bogie is hinged to the rocker about y at B and carries the middle and front wheels. A differential
couples the two rockers so that the body pitch is the mean of the two rocker pitches, i.e. the rocker
joint angles (relative to the body) obey q_left + q_right = 0. It is modelled as a stiff penalty
torque in the simulation layer (an MJCF equality constraint would bring the constraint solver into
every step, MJX notes).

Joint angle convention (MuJoCo hinge about +y): a positive angle pitches the link nose-down,
R(q) [x, z] = [x cos q + z sin q, -x sin q + z cos q].

TOML keys (all SI):

    family = "rocker_bogie"        name = "..."          gravity = 9.81 [m/s^2]    track = 0.80 [m]
    [body]    mass [kg], com [x, y, z] [m], size [lx, ly, lz] [m] (optional: inertia box)
    [rocker]  mass, com [x, z], rear_wheel [x, z], bogie_pivot [x, z]              (rover frame)
    [bogie]   mass, com [x, z], middle_wheel [x, z], front_wheel [x, z]           (relative to B)
    [wheels]  radius, width, mass, grousers (optional, int), grouser_height (optional) [m]
    [suspension] (optional) differential_stiffness [N m/rad], differential_damping [N m s/rad],
              joint_damping [N m s/rad], wheel_armature [kg m^2], link_thickness [m],
              lock = ["rocker", "bogie", "differential"]  (welded pivots: locked-joint variants)
"""
from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from rcast_jax.chassis import inertia
from rcast_jax.chassis.common import check_grousers, check_track, read_header, read_wheels
from rcast_jax.chassis.spec import BodySpec, GeomSpec, JointSpec
from rcast_jax.core.errors import ConfigError
from rcast_jax.core.pytree import pytree_dataclass
from rcast_jax.core.smath import xp_of
from rcast_jax.core.tomlcfg import Table

FAMILY = "rocker_bogie"
SIDES = ("left", "right")
WHEEL_POSITIONS = ("rear", "middle", "front")
# Wheel order used everywhere: rear_left, middle_left, front_left, rear_right, middle_right, front_right.
WHEEL_NAMES = tuple(f"{p}_{s}" for s in SIDES for p in WHEEL_POSITIONS)
LOCKABLE = ("rocker", "bogie", "differential")

DEFAULTS = dict(
    differential_stiffness=1.0e5,  # [N m/rad] stiff enough that q_l + q_r stays < 1e-3 rad
    differential_damping=50.0,     # [N m s/rad]
    joint_damping=1.0,             # [N m s/rad] passive pivot friction (zero at rest: no effect on statics)
    wheel_armature=0.01,           # [kg m^2] motor rotor inertia reflected to the wheel
    link_thickness=0.03,           # [m] inertia box thickness of rockers and bogies
)


@dataclasses.dataclass(frozen=True)
class RockerBogieConfig:
    """Typed rocker-bogie configuration (floats, SI). See the module docstring for the TOML keys."""

    name: str
    track: float
    gravity: float
    body_mass: float
    body_com: tuple
    body_size: tuple
    rocker_mass: float
    rocker_com: tuple
    rear_wheel: tuple
    bogie_pivot: tuple
    bogie_mass: float
    bogie_com: tuple
    middle_wheel: tuple
    front_wheel: tuple
    wheel_radius: float
    wheel_width: float
    wheel_mass: float
    grousers: int = 0
    grouser_height: float = 0.0
    differential_stiffness: float = DEFAULTS["differential_stiffness"]
    differential_damping: float = DEFAULTS["differential_damping"]
    joint_damping: float = DEFAULTS["joint_damping"]
    wheel_armature: float = DEFAULTS["wheel_armature"]
    link_thickness: float = DEFAULTS["link_thickness"]
    lock: tuple = ()
    source: str = "<built-in>"

    family = FAMILY

    @property
    def n_wheels(self) -> int:
        return 6

    @property
    def total_mass(self) -> float:
        return self.body_mass + 2 * (self.rocker_mass + self.bogie_mass) + 6 * self.wheel_mass

    def params(self, xp=jnp) -> "RockerBogieParams":
        """Differentiable / batchable parameters of this config (jax arrays; ``xp=np`` for float64 numpy)."""
        a = lambda x: xp.asarray(x, dtype=float)  # noqa: E731
        return RockerBogieParams(
            body_mass=a(self.body_mass), body_com=a(self.body_com), body_size=a(self.body_size),
            rocker_mass=a(self.rocker_mass), rocker_com=a(self.rocker_com), rear_wheel=a(self.rear_wheel),
            bogie_pivot=a(self.bogie_pivot), bogie_mass=a(self.bogie_mass), bogie_com=a(self.bogie_com),
            middle_wheel=a(self.middle_wheel), front_wheel=a(self.front_wheel),
            wheel_radius=a(self.wheel_radius), wheel_width=a(self.wheel_width), wheel_mass=a(self.wheel_mass),
            track=a(self.track), link_thickness=a(self.link_thickness),
            differential_stiffness=a(self.differential_stiffness),
            differential_damping=a(self.differential_damping),
        )

    def replace(self, **changes) -> "RockerBogieConfig":
        cfg = dataclasses.replace(self, **changes)
        validate(cfg)
        return cfg


@pytree_dataclass
class RockerBogieParams:
    """Continuous rocker-bogie parameters (leaves); same meaning and units as the config fields."""

    body_mass: jnp.ndarray
    body_com: jnp.ndarray
    body_size: jnp.ndarray
    rocker_mass: jnp.ndarray
    rocker_com: jnp.ndarray
    rear_wheel: jnp.ndarray
    bogie_pivot: jnp.ndarray
    bogie_mass: jnp.ndarray
    bogie_com: jnp.ndarray
    middle_wheel: jnp.ndarray
    front_wheel: jnp.ndarray
    wheel_radius: jnp.ndarray
    wheel_width: jnp.ndarray
    wheel_mass: jnp.ndarray
    track: jnp.ndarray
    link_thickness: jnp.ndarray
    differential_stiffness: jnp.ndarray
    differential_damping: jnp.ndarray


# ---------------------------------------------------------------------------------------- loading
def from_table(t: Table) -> RockerBogieConfig:
    """Read and validate a rocker-bogie config from a strict TOML table."""
    src, name, gravity, track = read_header(t, FAMILY, "rocker_bogie")

    b = t.table("body")
    body_mass = b.number("mass", gt=0.0, unit="kg")
    body_com = b.vector("com", 3, unit="m")
    r = t.table("rocker")
    rocker_mass = r.number("mass", gt=0.0, unit="kg")
    rocker_com = r.vector("com", 2, unit="m")
    rear = r.vector("rear_wheel", 2, unit="m")
    pivot = r.vector("bogie_pivot", 2, unit="m")
    r.finish()
    g = t.table("bogie")
    bogie_mass = g.number("mass", gt=0.0, unit="kg")
    bogie_com = g.vector("com", 2, unit="m")
    middle = g.vector("middle_wheel", 2, unit="m")
    front = g.vector("front_wheel", 2, unit="m")
    g.finish()
    wheels = read_wheels(t)
    wheelbase = front[0] + pivot[0] - rear[0]
    default_size = (max(abs(wheelbase), 0.1), 0.75 * track, 0.2)
    body_size = b.vector("size", 3, default=default_size, gt=0.0, unit="m")
    b.finish()
    s = t.table("suspension", required=False)
    kw = {k: s.number(k, default=v, ge=0.0) for k, v in DEFAULTS.items() if k != "link_thickness"}
    kw["link_thickness"] = s.number("link_thickness", default=DEFAULTS["link_thickness"], gt=0.0, unit="m")
    lock = s.strings("lock", default=(), choices=LOCKABLE)
    s.finish()
    t.finish()
    cfg = RockerBogieConfig(
        name=name, track=track, gravity=gravity, body_mass=body_mass, body_com=body_com,
        body_size=tuple(body_size), rocker_mass=rocker_mass, rocker_com=rocker_com, rear_wheel=rear,
        bogie_pivot=pivot, bogie_mass=bogie_mass, bogie_com=bogie_com, middle_wheel=middle,
        front_wheel=front, lock=tuple(lock), source=src, **wheels, **kw)
    validate(cfg)
    return cfg


def validate(cfg: RockerBogieConfig) -> None:
    """Geometric sanity: the six wheels can stand on flat ground and do not overlap.

    Raises ConfigError naming the file, key and allowed range.
    """
    src = cfg.source
    r = cfg.wheel_radius
    check_track(cfg)
    if math.dist(cfg.middle_wheel, cfg.front_wheel) < 1e-9:
        raise ConfigError(src, "bogie.front_wheel", "coincides with bogie.middle_wheel",
                          "a point distinct from bogie.middle_wheel")
    # Nominal flat-ground pose must exist and keep the wheels in rear < middle < front order.
    try:
        pitch, bogie = flat_pose_angles(cfg)
    except ValueError as exc:
        raise ConfigError(src, "rocker.rear_wheel", f"admits no pose with all six wheels on flat ground ({exc})",
                          "a geometry where the rear wheel can reach the bogie wheels' ground line") from None
    c = planar_wheel_centres(cfg, pitch, bogie)
    names = ("rocker.rear_wheel", "bogie.middle_wheel", "bogie.front_wheel")
    xs = [c["rear"][0], c["middle"][0], c["front"][0]]
    if not (xs[0] < xs[1] < xs[2]):
        raise ConfigError(src, "bogie.front_wheel", "gives wheels out of order on flat ground "
                          f"(x rear/middle/front = {xs[0]:.3f}/{xs[1]:.3f}/{xs[2]:.3f} m)",
                          "rear x < middle x < front x in the flat-ground pose")
    for (a, b, key) in ((c["rear"], c["middle"], names[1]), (c["middle"], c["front"], names[2])):
        gap = math.dist(a, b)
        if gap < 2.0 * r:
            raise ConfigError(src, key, f"puts adjacent wheels {gap:.3f} m apart, so they overlap",
                              f"centre distance >= 2 * wheels.radius = {2 * r:.3f} m")
    ground = c["rear"][1] - r
    for key, p in (("origin (rocker pivot)", (0.0, 0.0)), ("rocker.bogie_pivot", c["pivot"])):
        if p[1] - ground <= 0.0:
            raise ConfigError(src, key if key.startswith("rocker.") else "rocker.rear_wheel",
                              f"lies {ground - p[1]:.3f} m below the ground when the wheels stand on flat ground, "
                              "so the wheels cannot touch the ground",
                              "pivots above the wheels' contact line (clearance > 0)")
    check_grousers(cfg)


# ---------------------------------------------------------------------------------------- geometry
def rot(q, p):
    """Hinge rotation about +y applied to planar points p = [..., (x, z)] (MuJoCo sign convention)."""
    xp = xp_of(q, p)
    c, s = xp.cos(q), xp.sin(q)
    p = xp.asarray(p)
    return xp.stack([p[..., 0] * c + p[..., 1] * s, -p[..., 0] * s + p[..., 1] * c], axis=-1)


def planar_wheel_centres(cfg, pitch, bogie_angle):
    """Wheel centres and bogie pivot in the rover frame for rocker pitch / bogie joint angle [rad].

    ``cfg`` may be a config or params (anything with the geometry fields). Returns a dict of (x, z).
    """
    rear = rot(pitch, cfg.rear_wheel)
    pivot = rot(pitch, cfg.bogie_pivot)
    phi = pitch + bogie_angle
    middle = pivot + rot(phi, cfg.middle_wheel)
    front = pivot + rot(phi, cfg.front_wheel)
    return {"rear": rear, "pivot": pivot, "middle": middle, "front": front}


def _solve_sin_cos(a, b, c, near=0.0):
    """Solve a sin(x) + b cos(x) = c for the root nearest ``near`` (ValueError if none)."""
    amp = math.hypot(a, b)
    if amp < 1e-15 or abs(c) > amp * (1 + 1e-12):
        raise ValueError("no real solution")
    base = math.atan2(a, b)  # a sin x + b cos x = amp cos(x - base)
    d = math.acos(max(-1.0, min(1.0, c / amp)))
    roots = [base + d, base - d]
    roots = [math.remainder(x - near, 2 * math.pi) + near for x in roots]
    return min(roots, key=lambda x: abs(x - near))


def pose_for_heights(cfg, h_rear, h_middle, h_front):
    """Rocker pitch and bogie joint angle [rad] putting the wheel centres at the given heights.

    Heights are relative to the rocker pivot (z in the rover frame). Closed-form (two sin/cos equations)
    with the branch nearest the nominal pose; raises ValueError if unreachable.
    """
    w = np.subtract(cfg.middle_wheel, cfg.front_wheel)
    # z of R(phi) w = -w_x sin(phi) + w_z cos(phi) = h_middle - h_front
    phi = _solve_sin_cos(-w[0], w[1], h_middle - h_front)
    # pitch: z of R(p)(rear - pivot) = h_rear - h_middle + z of R(phi) middle
    m_z = float(rot(phi, cfg.middle_wheel)[1])
    v = np.subtract(cfg.rear_wheel, cfg.bogie_pivot)
    pitch = _solve_sin_cos(-v[0], v[1], h_rear - h_middle + m_z)
    return pitch, phi - pitch


def flat_pose_angles(cfg):
    """(pitch, bogie joint angle) [rad] with all three wheels of a side at the same height."""
    return pose_for_heights(cfg, 0.0, 0.0, 0.0)


# ---------------------------------------------------------------------------------------- body table
def body_table(cfg, p: RockerBogieParams | None = None) -> list[BodySpec]:
    """Bodies of the rover in MuJoCo order (values are jax arrays when ``p`` is given)."""
    p = cfg.params(np) if p is None else p
    xp = xp_of(p.wheel_radius, p.track, p.rear_wheel)
    locked = set(cfg.lock)
    d_half = 0.5 * p.track
    r, wdt = p.wheel_radius, p.wheel_width
    wheel_inertia = inertia.cylinder_y(p.wheel_mass, r, wdt)
    rocker_inertia = inertia.link_box(p.rocker_mass, xp.stack([xp.zeros(2), p.rear_wheel, p.bogie_pivot]),
                                      p.link_thickness)
    bogie_inertia = inertia.link_box(p.bogie_mass, xp.stack([xp.zeros(2), p.middle_wheel, p.front_wheel]),
                                     p.link_thickness)
    body_inertia = inertia.box(p.body_mass, p.body_size[0], p.body_size[1], p.body_size[2])
    z3 = xp.zeros(3)
    xz = lambda v, y=0.0: xp.stack([v[0], xp.asarray(y, dtype=v.dtype), v[1]])  # noqa: E731

    hw = 0.5 * float(cfg.wheel_width)
    rw = float(cfg.wheel_radius)
    bodies = [BodySpec(
        name="chassis", parent="world", pos=z3, mass=p.body_mass, com=p.body_com, inertia=body_inertia,
        joint=JointSpec("root", kind="free", role="free"),
        geoms=(GeomSpec("box", tuple(0.5 * np.asarray(cfg.body_size)), pos=tuple(cfg.body_com),
                        rgba="0.85 0.75 0.5 1"),),
    )]
    spin = JointSpec("", role="spin", armature=cfg.wheel_armature)
    susp_damping = cfg.joint_damping
    widx = 0
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        rear_c, piv = tuple(cfg.rear_wheel), tuple(cfg.bogie_pivot)
        bodies.append(BodySpec(
            name=f"rocker_{side}", parent="chassis", pos=xp.stack([0.0 * d_half, sgn * d_half, 0.0 * d_half]),
            mass=p.rocker_mass, com=xz(p.rocker_com), inertia=rocker_inertia,
            joint=JointSpec(f"rocker_{side}", role="suspension", damping=susp_damping,
                            locked="rocker" in locked),
            geoms=(GeomSpec("capsule", (0.015,), fromto=(0, 0, 0, rear_c[0], 0, rear_c[1])),
                   GeomSpec("capsule", (0.015,), fromto=(0, 0, 0, piv[0], 0, piv[1]))),
        ))
        bodies.append(_wheel(f"rear_{side}", f"rocker_{side}", xz(p.rear_wheel), p.wheel_mass, wheel_inertia,
                             spin, rw, hw, widx))
        widx += 1
        mid_c, fr_c = tuple(cfg.middle_wheel), tuple(cfg.front_wheel)
        bodies.append(BodySpec(
            name=f"bogie_{side}", parent=f"rocker_{side}", pos=xz(p.bogie_pivot), mass=p.bogie_mass,
            com=xz(p.bogie_com), inertia=bogie_inertia,
            joint=JointSpec(f"bogie_{side}", role="suspension", damping=susp_damping, locked="bogie" in locked),
            geoms=(GeomSpec("capsule", (0.012,), fromto=(0, 0, 0, mid_c[0], 0, mid_c[1])),
                   GeomSpec("capsule", (0.012,), fromto=(0, 0, 0, fr_c[0], 0, fr_c[1]))),
        ))
        for pos_name, rel in (("middle", p.middle_wheel), ("front", p.front_wheel)):
            bodies.append(_wheel(f"{pos_name}_{side}", f"bogie_{side}", xz(rel), p.wheel_mass, wheel_inertia,
                                 spin, rw, hw, widx))
            widx += 1
    return bodies


def _wheel(name, parent, pos, mass, inertia_, spin, r, hw, idx):
    return BodySpec(
        name=f"wheel_{name}", parent=parent, pos=pos, mass=mass, com=0.0 * pos, inertia=inertia_,
        joint=dataclasses.replace(spin, name=f"spin_{name}"),
        geoms=(GeomSpec("cylinder_y", (r, hw), rgba="0.3 0.3 0.3 1"),),
        wheel=idx,
    )


def differential_pairs(cfg) -> tuple[tuple[str, str], ...]:
    """Joint pairs coupled by a differential (q_a + q_b = 0); none if the rockers are welded."""
    if "rocker" in cfg.lock or "differential" in cfg.lock:
        return ()
    return (("rocker_left", "rocker_right"),)


def flat_qpos(cfg, layout, ground_z: float = 0.0, rear_x: float = 0.0, depth: float = 0.0):
    """qpos (numpy, float64) of the rover at rest with all six wheels on flat ground.

    ``rear_x``: world x of the rear wheel centres [m]; ``depth``: initial penetration [m] (a small
    value close to the static one avoids a drop transient). Rockers sit at zero joint angle (body pitch
    equals rocker pitch), bogies at the flat-ground angle.
    """
    pitch, bogie = flat_pose_angles(cfg)
    c = planar_wheel_centres(cfg, pitch, bogie)
    q = np.zeros(layout.nq)
    q[0] = rear_x - float(c["rear"][0])
    q[1] = 0.0
    q[2] = ground_z + cfg.wheel_radius - depth - float(c["rear"][1])
    q[3:7] = (math.cos(0.5 * pitch), 0.0, math.sin(0.5 * pitch), 0.0)
    for name, qadr in zip(layout.suspension_names, layout.suspension_qpos):
        q[qadr] = bogie if name.startswith("bogie") else 0.0
    return q


# ---------------------------------------------------------------------------------------- array-built variants
# The same geometry as above for arrays inside jit / vmap / grad (rcast_jax.chassis.variants): no Python
# branches on values, validity as boolean masks in the order of ``validate``'s checks.

# Fields a sweep may vary (besides grousers, grouser_height, gravity), with their lower bounds:
# (bound, inclusive); None: any value. Vector fields take a component (``rear_wheel.x``).
SWEEPABLE = dict(body_mass=(0.0, False), body_com=None, body_size=(0.0, False), rocker_mass=(0.0, False),
                 rocker_com=None, rear_wheel=None, bogie_pivot=None, bogie_mass=(0.0, False), bogie_com=None,
                 middle_wheel=None, front_wheel=None, wheel_radius=(0.0, False), wheel_width=(0.0, False),
                 wheel_mass=(0.0, False), track=(0.0, False), link_thickness=(0.0, False),
                 differential_stiffness=(0.0, True), differential_damping=(0.0, True))

# (key, problem) of each validity check, in the order ``validate`` makes them; code = index + 1.
REASONS = (
    ("track", "leaves the two wheel sides overlapping (track <= wheels.width)"),
    ("bogie.front_wheel", "coincides with bogie.middle_wheel"),
    ("rocker.rear_wheel", "admits no pose with all six wheels on flat ground"),
    ("bogie.front_wheel", "gives wheels out of order on flat ground (rear x < middle x < front x fails)"),
    ("bogie.middle_wheel", "puts the rear and middle wheels closer than 2 * wheels.radius, so they overlap"),
    ("bogie.front_wheel", "puts the middle and front wheels closer than 2 * wheels.radius, so they overlap"),
    ("rocker.rear_wheel", "puts the rocker pivot below the ground when the wheels stand on flat ground"),
    ("rocker.bogie_pivot", "lies below the ground when the wheels stand on flat ground"),
    ("wheels.grouser_height", "is not below wheels.radius"),
)


def solve_sin_cos_xp(a, b, c):
    """Array form of :func:`_solve_sin_cos` (root nearest 0): (root, solvable mask)."""
    xp = xp_of(a, b, c)
    amp = xp.hypot(a, b)
    ok = (amp >= 1e-15) & (xp.abs(c) <= amp * (1 + 1e-12))
    amp_safe = xp.where(amp >= 1e-15, amp, 1.0)  # guard: no direction at all (reported through ``ok``)
    base = xp.arctan2(a, b)
    d = xp.arccos(xp.clip(c / amp_safe, -1.0, 1.0))
    two_pi = 2.0 * math.pi
    r1, r2 = base + d, base - d
    r1 = r1 - two_pi * xp.round(r1 / two_pi)  # IEEE remainder, as math.remainder
    r2 = r2 - two_pi * xp.round(r2 / two_pi)
    return xp.where(xp.abs(r1) <= xp.abs(r2), r1, r2), ok


def flat_pose_xp(p):
    """(pitch, bogie angle, solvable) of the flat-ground pose from params ``p`` (arrays)."""
    w = p.middle_wheel - p.front_wheel
    phi, ok1 = solve_sin_cos_xp(-w[0], w[1], 0.0 * w[0])
    m_z = rot(phi, p.middle_wheel)[1]
    v = p.rear_wheel - p.bogie_pivot
    pitch, ok2 = solve_sin_cos_xp(-v[0], v[1], m_z)
    return pitch, phi - pitch, ok1 & ok2


def array_checks(cfg0, p, grouser_height):
    """Boolean 'bad' flags in the order of :data:`REASONS` for params ``p`` (arrays, one variant)."""
    xp = xp_of(p.wheel_radius, p.track)
    r = p.wheel_radius
    pitch, bogie, ok, c = flat_centres_xp(p)
    ground = c["rear"][1] - r
    order, rm_overlap, mf_overlap = wheel_spacing_checks(c, r)
    return (p.track <= p.wheel_width, xp.sqrt(xp.sum((p.middle_wheel - p.front_wheel) ** 2)) < 1e-9, ~ok,
            order, rm_overlap, mf_overlap, 0.0 - ground <= 0.0, c["pivot"][1] - ground <= 0.0,
            ~((grouser_height >= 0.0) & (grouser_height < r)))


def flat_centres_xp(p):
    """(pitch, bogie angle, solvable, planar wheel centres) of the flat-ground pose (arrays); ``p`` may be
    rocker-bogie params or the planar equivalent of another family."""
    pitch, bogie, ok = flat_pose_xp(p)
    return pitch, bogie, ok, planar_wheel_centres(p, pitch, bogie)


def wheel_spacing_checks(c, r):
    """'bad' flags: wheels out of rear < middle < front order; rear-middle and middle-front wheels overlapping."""
    xp = xp_of(r, c["rear"])
    dist = lambda a, b: xp.sqrt(xp.sum((a - b) ** 2))  # noqa: E731
    return (~((c["rear"][0] < c["middle"][0]) & (c["middle"][0] < c["front"][0])),
            dist(c["rear"], c["middle"]) < 2.0 * r, dist(c["middle"], c["front"]) < 2.0 * r)


def planar_flat_qpos(p_planar, radius, layout, joint_prefix: str, ground_z=0.0, rear_x=0.0, depth=0.0):
    """qpos of the rover at rest on flat ground from planar geometry ``p_planar`` (array form): root
    position and pitch, and the planar pivot joints (names starting with ``joint_prefix``) at the bogie angle."""
    import jax.numpy as xp
    pitch, bogie, _, c = flat_centres_xp(p_planar)
    q = xp.zeros(layout.nq, dtype=radius.dtype)
    q = q.at[0].set(rear_x - c["rear"][0])
    q = q.at[2].set(ground_z + radius - depth - c["rear"][1])
    q = q.at[3].set(xp.cos(0.5 * pitch)).at[5].set(xp.sin(0.5 * pitch))
    for name, qadr in zip(layout.suspension_names, layout.suspension_qpos):
        if name.startswith(joint_prefix):
            q = q.at[qadr].set(bogie)
    return q


def flat_qpos_xp(cfg0, p, layout, ground_z=0.0, rear_x=0.0, depth=0.0):
    """Array form of :func:`flat_qpos` (the rover at rest on flat ground) from params ``p``."""
    return planar_flat_qpos(p, p.wheel_radius, layout, "bogie", ground_z, rear_x, depth)


def wheelbase_xp(cfg0, p):
    """Front minus rear wheel-centre x in the flat-ground pose [m]."""
    c = flat_centres_xp(p)[3]
    return c["front"][0] - c["rear"][0]


def total_mass_xp(cfg0, p):
    return p.body_mass + 2 * (p.rocker_mass + p.bogie_mass) + 6 * p.wheel_mass
