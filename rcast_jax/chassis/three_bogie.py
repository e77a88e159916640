"""Six-wheel three-bogie chassis after the RCL concept for ExoMars (RCAST paper, Fig. 1; Kucherenko 2003).

Three suspension linkages: a left and a right longitudinal bogie (pitch about y at the body) carrying the
front and middle wheel legs, and a transverse rear bogie (roll about x) carrying the two rear legs.
Per wheel a leg hangs from its bogie on an actuated **walking** hinge (about y); the four side-bogie legs
have a passive compliant **knee** hinge in series (about y, torsion spring); the front and rear legs end
in an actuated **steering** hinge (about z) above the wheel; every wheel spins on its own hinge.

DOF count (the paper's): 7 passive (2 side-bogie pitch + 1 rear-bogie roll + 4 knees), 4 steering,
6 walking, 6 wheel spin; plus the free body. Any joint group can be welded (``[suspension] lock``): the
paper's Fig. 4 "approximated rocker-bogie" welds the rear-bogie roll, walking, knee and steering joints
(``configs/chassis/three_bogie_locked.toml``); what remains is a rocker-bogie whose rocker is the body
and whose two sides are rigidly coupled, so the quasi-static rocker-bogie analysis applies to the
equivalent geometry (:func:`quasistatic_config`).

Rover frame (SI): x forward, y left, z up; origin at the body reference point. Leg geometry: a leg's
walking hinge sits at its leg top; the wheel centre is ``legs.length`` below it (at walking angle 0).

TOML keys:

    family = "three_bogie"   name   gravity [m/s^2]   track [m] (wheel-plane separation)
    [body]        mass, com [x, y, z], size [lx, ly, lz] (optional)
    [side_bogie]  pivot [x, z] (at y = +-track/2), mass, com [x, z] (rel. pivot),
                  front_leg [x, z], middle_leg [x, z] (leg tops rel. pivot)
    [rear_bogie]  pivot [x, z] (at y = 0), mass, com [x, z] (rel. pivot), leg [x, z] (leg tops at y = +-track/2)
    [legs]        length [m], mass [kg], walking_angle_deg (nominal), knee_stiffness [N m/rad], knee_damping
    [wheels]      radius, width, mass, grousers, grouser_height
    [suspension]  joint_damping, wheel_armature, link_thickness, servo_kp [N m/rad], servo_kd [N m s/rad],
                  lock = ["rear_roll", "walking", "knee", "steering", "side_pitch"]
"""
from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from rcast_jax.chassis import inertia
from rcast_jax.chassis.common import check_grousers, check_track, read_header, read_wheels
from rcast_jax.chassis.rocker_bogie import RockerBogieConfig, pose_for_heights
from rcast_jax.chassis.spec import HOLD_KD, HOLD_KP, BodySpec, GeomSpec, JointSpec
from rcast_jax.core.errors import ConfigError
from rcast_jax.core.pytree import pytree_dataclass
from rcast_jax.core.smath import xp_of
from rcast_jax.core.tomlcfg import Table

FAMILY = "three_bogie"
WHEEL_NAMES = ("rear_left", "middle_left", "front_left", "rear_right", "middle_right", "front_right")
LOCKABLE = ("rear_roll", "walking", "knee", "steering", "side_pitch")
STEERED = ("front_left", "front_right", "rear_left", "rear_right")
KNEED = ("front_left", "middle_left", "front_right", "middle_right")


@dataclasses.dataclass(frozen=True)
class ThreeBogieConfig:
    name: str
    track: float
    gravity: float
    body_mass: float
    body_com: tuple
    body_size: tuple
    side_pivot: tuple
    side_mass: float
    side_com: tuple
    front_leg: tuple
    middle_leg: tuple
    rear_pivot: tuple
    rear_mass: float
    rear_com: tuple
    rear_leg: tuple
    leg_length: float
    leg_mass: float
    walking_angle_deg: float
    knee_stiffness: float
    knee_damping: float
    wheel_radius: float
    wheel_width: float
    wheel_mass: float
    grousers: int = 0
    grouser_height: float = 0.0
    joint_damping: float = 1.0
    wheel_armature: float = 0.01
    link_thickness: float = 0.03
    servo_kp: float = HOLD_KP
    servo_kd: float = HOLD_KD
    lock: tuple = ()
    source: str = "<built-in>"

    family = FAMILY
    differential_stiffness = 0.0
    differential_damping = 0.0

    @property
    def n_wheels(self) -> int:
        return 6

    @property
    def total_mass(self) -> float:
        return self.body_mass + 2 * self.side_mass + self.rear_mass + 6 * (self.leg_mass + self.wheel_mass)

    def params(self, xp=jnp) -> "ThreeBogieParams":
        a = lambda x: xp.asarray(x, dtype=float)  # noqa: E731
        return ThreeBogieParams(**{f.name: a(getattr(self, f.name)) for f in dataclasses.fields(ThreeBogieParams)})

    def replace(self, **changes) -> "ThreeBogieConfig":
        cfg = dataclasses.replace(self, **changes)
        validate(cfg)
        return cfg

    # wheel centres (x, z) of one side in the body / side-bogie frames, at the nominal walking angle
    def leg_offset(self):
        a = math.radians(self.walking_angle_deg)
        return np.array([self.leg_length * math.sin(a), -self.leg_length * math.cos(a)])


@pytree_dataclass
class ThreeBogieParams:
    body_mass: jnp.ndarray
    body_com: jnp.ndarray
    body_size: jnp.ndarray
    side_pivot: jnp.ndarray
    side_mass: jnp.ndarray
    side_com: jnp.ndarray
    front_leg: jnp.ndarray
    middle_leg: jnp.ndarray
    rear_pivot: jnp.ndarray
    rear_mass: jnp.ndarray
    rear_com: jnp.ndarray
    rear_leg: jnp.ndarray
    leg_length: jnp.ndarray
    leg_mass: jnp.ndarray
    wheel_radius: jnp.ndarray
    wheel_width: jnp.ndarray
    wheel_mass: jnp.ndarray
    track: jnp.ndarray
    link_thickness: jnp.ndarray


def from_table(t: Table) -> ThreeBogieConfig:
    src, name, gravity, track = read_header(t, FAMILY, FAMILY)
    b = t.table("body")
    body_mass = b.number("mass", gt=0.0, unit="kg")
    body_com = b.vector("com", 3, unit="m")
    body_size = b.vector("size", 3, default=(0.9, 0.6 * track, 0.2), gt=0.0, unit="m")
    b.finish()
    s = t.table("side_bogie")
    side_pivot = s.vector("pivot", 2, unit="m")
    side_mass = s.number("mass", gt=0.0, unit="kg")
    side_com = s.vector("com", 2, unit="m")
    front_leg = s.vector("front_leg", 2, unit="m")
    middle_leg = s.vector("middle_leg", 2, unit="m")
    s.finish()
    r = t.table("rear_bogie")
    rear_pivot = r.vector("pivot", 2, unit="m")
    rear_mass = r.number("mass", gt=0.0, unit="kg")
    rear_com = r.vector("com", 2, unit="m")
    rear_leg = r.vector("leg", 2, unit="m")
    r.finish()
    lg = t.table("legs")
    leg_length = lg.number("length", gt=0.0, unit="m")
    leg_mass = lg.number("mass", gt=0.0, unit="kg")
    walking = lg.number("walking_angle_deg", default=0.0, gt=-60.0, lt=60.0, unit="deg")
    knee_k = lg.number("knee_stiffness", default=2000.0, gt=0.0, unit="N m/rad")
    knee_c = lg.number("knee_damping", default=20.0, ge=0.0, unit="N m s/rad")
    lg.finish()
    wheels = read_wheels(t)
    su = t.table("suspension", required=False)
    kw = dict(joint_damping=su.number("joint_damping", default=1.0, ge=0.0),
              wheel_armature=su.number("wheel_armature", default=0.01, ge=0.0),
              link_thickness=su.number("link_thickness", default=0.03, gt=0.0),
              servo_kp=su.number("servo_kp", default=HOLD_KP, gt=0.0),
              servo_kd=su.number("servo_kd", default=HOLD_KD, ge=0.0))
    lock = su.strings("lock", default=(), choices=LOCKABLE)
    su.finish()
    t.finish()
    cfg = ThreeBogieConfig(
        name=name, track=track, gravity=gravity, body_mass=body_mass, body_com=body_com, body_size=tuple(body_size),
        side_pivot=side_pivot, side_mass=side_mass, side_com=side_com, front_leg=front_leg, middle_leg=middle_leg,
        rear_pivot=rear_pivot, rear_mass=rear_mass, rear_com=rear_com, rear_leg=rear_leg, leg_length=leg_length,
        leg_mass=leg_mass, walking_angle_deg=walking, knee_stiffness=knee_k, knee_damping=knee_c,
        lock=tuple(lock), source=src, **wheels, **kw)
    validate(cfg)
    return cfg


def validate(cfg: ThreeBogieConfig) -> None:
    src = cfg.source
    check_track(cfg)
    if cfg.leg_length <= cfg.wheel_radius:
        raise ConfigError(src, "legs.length", f"= {cfg.leg_length:g} m puts the bogie inside the wheel",
                          f"> wheels.radius = {cfg.wheel_radius:g} m")
    q = quasistatic_config(cfg)
    try:
        pitch, bog = pose_for_heights(q, 0.0, 0.0, 0.0)
    except ValueError as exc:
        raise ConfigError(src, "rear_bogie.leg", f"admits no pose with all six wheels on flat ground ({exc})",
                          "a geometry where the rear wheels reach the side bogies' ground line") from None
    from rcast_jax.chassis.rocker_bogie import planar_wheel_centres
    c = planar_wheel_centres(q, pitch, bog)
    xs = [float(c["rear"][0]), float(c["middle"][0]), float(c["front"][0])]
    if not (xs[0] < xs[1] < xs[2]):
        raise ConfigError(src, "side_bogie.front_leg", f"gives wheels out of order (x = {xs})",
                          "rear x < middle x < front x on flat ground")
    for a, b_, key in ((c["rear"], c["middle"], "side_bogie.middle_leg"), (c["middle"], c["front"],
                                                                         "side_bogie.front_leg")):
        gap = float(np.hypot(*(np.asarray(a) - np.asarray(b_))))
        if gap < 2 * cfg.wheel_radius:
            raise ConfigError(src, key, f"puts adjacent wheels {gap:.3f} m apart, so they overlap",
                              f">= 2 * wheels.radius = {2 * cfg.wheel_radius:.3f} m")
    check_grousers(cfg)


def quasistatic_config(cfg: ThreeBogieConfig) -> RockerBogieConfig:
    """The planar rocker-bogie equivalent of the locked chassis: rocker = body (+ rear bogie and rear legs),
    bogie = side bogie (+ its two legs). Valid when the rear roll, walking, knee and steering joints are
    welded (Fig. 4 variant) or, for symmetric planar loading, whenever those joints stay at their set points."""
    off = cfg.leg_offset()
    rp = np.asarray(cfg.rear_pivot)
    rear_wheel = rp + np.asarray(cfg.rear_leg) + off
    # body + rear bogie (whole) lumped at their combined centre of mass (x, z); the rear legs form the "rocker"
    m_body = cfg.body_mass + cfg.rear_mass
    com_body = (cfg.body_mass * np.array([cfg.body_com[0], cfg.body_com[2]]) + cfg.rear_mass * (rp + cfg.rear_com)) / m_body
    rear_leg_com = rp + np.asarray(cfg.rear_leg) + 0.5 * off
    sp = np.asarray(cfg.side_pivot)
    legs = [np.asarray(cfg.front_leg), np.asarray(cfg.middle_leg)]
    m_bog = cfg.side_mass + 2 * cfg.leg_mass
    com_bog = (cfg.side_mass * np.asarray(cfg.side_com) + sum(cfg.leg_mass * (leg + 0.5 * off) for leg in legs)) / m_bog
    return RockerBogieConfig(
        name=f"{cfg.name} (rocker-bogie equivalent)", track=cfg.track, gravity=cfg.gravity, body_mass=m_body,
        body_com=(float(com_body[0]), 0.0, float(com_body[1])), body_size=cfg.body_size, rocker_mass=cfg.leg_mass,
        rocker_com=tuple(map(float, rear_leg_com)), rear_wheel=tuple(map(float, rear_wheel)),
        bogie_pivot=tuple(map(float, sp)), bogie_mass=m_bog, bogie_com=tuple(map(float, com_bog)),
        middle_wheel=tuple(map(float, legs[1] + off)), front_wheel=tuple(map(float, legs[0] + off)),
        wheel_radius=cfg.wheel_radius, wheel_width=cfg.wheel_width, wheel_mass=cfg.wheel_mass,
        lock=("rocker", "differential"), source=cfg.source)


def body_table(cfg: ThreeBogieConfig, p: ThreeBogieParams | None = None) -> list[BodySpec]:
    p = cfg.params(np) if p is None else p
    xp = xp_of(p.wheel_radius, p.track)
    locked = set(cfg.lock)
    th = p.link_thickness
    z3 = xp.zeros(3)
    xz = lambda v, y=0.0: xp.stack([v[0], xp.asarray(y, dtype=float) + 0.0 * v[0], v[1]])  # noqa: E731
    wheel_inertia = inertia.cylinder_y(p.wheel_mass, p.wheel_radius, p.wheel_width)
    leg_inertia = inertia.box(p.leg_mass, th, th, p.leg_length)
    side_inertia = inertia.link_box(p.side_mass, xp.stack([xp.zeros(2), p.front_leg, p.middle_leg]), th)
    rear_inertia = inertia.box(p.rear_mass, th, p.track, th)
    body_inertia = inertia.box(p.body_mass, p.body_size[0], p.body_size[1], p.body_size[2])
    a = math.radians(cfg.walking_angle_deg)
    r, hw = float(cfg.wheel_radius), 0.5 * float(cfg.wheel_width)
    leg_vec = xp.stack([p.leg_length * math.sin(a), 0.0 * p.leg_length, -p.leg_length * math.cos(a)])
    vis = cfg.leg_offset()  # visual geometry from the config's floats (geoms never depend on traced params)
    bodies = [BodySpec(name="chassis", parent="world", pos=z3, mass=p.body_mass, com=p.body_com, inertia=body_inertia,
                       joint=JointSpec("root", kind="free", role="free"),
                       geoms=(GeomSpec("box", tuple(0.5 * np.asarray(cfg.body_size)), pos=tuple(cfg.body_com),
                                       rgba="0.85 0.75 0.5 1"),))]
    spin = JointSpec("", role="spin", armature=cfg.wheel_armature)
    widx = {n: i for i, n in enumerate(WHEEL_NAMES)}

    def leg_chain(wheel, parent, top):
        out = []
        steer = wheel in STEERED
        knee = wheel in KNEED
        out.append(BodySpec(name=f"leg_{wheel}", parent=parent, pos=top, mass=p.leg_mass, com=0.5 * leg_vec,
                            inertia=leg_inertia,
                            joint=JointSpec(f"walk_{wheel}", role="walk", damping=cfg.joint_damping,
                                            locked="walking" in locked),
                            geoms=(GeomSpec("capsule", (0.012,), fromto=(0.0, 0.0, 0.0, float(vis[0]), 0.0,
                                                                        float(vis[1]))),)))
        parent_leg = f"leg_{wheel}"
        if knee:
            out.append(BodySpec(name=f"knee_{wheel}", parent=parent_leg, pos=z3, mass=1e-3 * p.leg_mass, com=z3,
                                inertia=1e-3 * leg_inertia,
                                joint=JointSpec(f"knee_{wheel}", role="knee", damping=cfg.knee_damping,
                                                stiffness=cfg.knee_stiffness, locked="knee" in locked)))
            parent_leg = f"knee_{wheel}"
        if steer:
            out.append(BodySpec(name=f"steer_{wheel}", parent=parent_leg, pos=leg_vec, mass=1e-3 * p.leg_mass, com=z3,
                                inertia=1e-3 * leg_inertia,
                                joint=JointSpec(f"steer_{wheel}", axis=(0.0, 0.0, 1.0), role="steer",
                                                damping=cfg.joint_damping, locked="steering" in locked)))
            parent_leg, wpos = f"steer_{wheel}", z3
        else:
            wpos = leg_vec
        out.append(BodySpec(name=f"wheel_{wheel}", parent=parent_leg, pos=wpos, mass=p.wheel_mass, com=0.0 * z3,
                            inertia=wheel_inertia, joint=dataclasses.replace(spin, name=f"spin_{wheel}"),
                            geoms=(GeomSpec("cylinder_y", (r, hw), rgba="0.3 0.3 0.3 1"),), wheel=widx[wheel]))
        return out

    for side, sgn in (("left", 1.0), ("right", -1.0)):
        bodies.append(BodySpec(
            name=f"side_bogie_{side}", parent="chassis", pos=xz(p.side_pivot, sgn * 0.5 * p.track), mass=p.side_mass,
            com=xz(p.side_com), inertia=side_inertia,
            joint=JointSpec(f"side_pitch_{side}", role="suspension", damping=cfg.joint_damping,
                            locked="side_pitch" in locked),
            geoms=(GeomSpec("capsule", (0.015,), fromto=(0, 0, 0, cfg.front_leg[0], 0, cfg.front_leg[1])),
                   GeomSpec("capsule", (0.015,), fromto=(0, 0, 0, cfg.middle_leg[0], 0, cfg.middle_leg[1])))))
        for pos_name, top in (("middle", p.middle_leg), ("front", p.front_leg)):
            bodies += leg_chain(f"{pos_name}_{side}", f"side_bogie_{side}", xz(top))
    bodies.append(BodySpec(name="rear_bogie", parent="chassis", pos=xz(p.rear_pivot), mass=p.rear_mass,
                           com=xz(p.rear_com), inertia=rear_inertia,
                           joint=JointSpec("rear_roll", axis=(1.0, 0.0, 0.0), role="suspension",
                                           damping=cfg.joint_damping, locked="rear_roll" in locked),
                           geoms=(GeomSpec("capsule", (0.015,), fromto=(cfg.rear_leg[0], 0.5 * cfg.track,
                                                                        cfg.rear_leg[1], cfg.rear_leg[0],
                                                                        -0.5 * cfg.track, cfg.rear_leg[1])),)))
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        bodies += leg_chain(f"rear_{side}", "rear_bogie", xz(p.rear_leg, sgn * 0.5 * p.track))
    return bodies


def joint_roles(cfg) -> dict:
    return {"suspension": ("side_pitch_left", "side_pitch_right", "rear_roll"),
            "knee": tuple(f"knee_{w}" for w in KNEED),
            "walk": tuple(f"walk_{w}" for w in WHEEL_NAMES),
            "steer": tuple(f"steer_{w}" for w in STEERED),
            "spin": tuple(f"spin_{w}" for w in WHEEL_NAMES)}


def motor_joints(cfg) -> tuple[str, ...]:
    locked = set(cfg.lock)
    out = [f"spin_{w}" for w in WHEEL_NAMES]
    if "walking" not in locked:
        out += [f"walk_{w}" for w in WHEEL_NAMES]
    if "steering" not in locked:
        out += [f"steer_{w}" for w in STEERED]
    return tuple(out)


def flat_qpos(cfg, layout, ground_z: float = 0.0, rear_x: float = 0.0, depth: float = 0.0):
    """qpos at rest on flat ground (joints at their set points; side bogies at the flat-ground angle)."""
    q = quasistatic_config(cfg)
    pitch, bogie = pose_for_heights(q, 0.0, 0.0, 0.0)
    from rcast_jax.chassis.rocker_bogie import planar_wheel_centres
    c = planar_wheel_centres(q, pitch, bogie)
    out = np.zeros(layout.nq)
    out[0] = rear_x - float(c["rear"][0])
    out[2] = ground_z + cfg.wheel_radius - depth - float(c["rear"][1])
    out[3:7] = (math.cos(0.5 * pitch), 0.0, math.sin(0.5 * pitch), 0.0)
    for name, adr in zip(layout.suspension_names, layout.suspension_qpos):
        if name.startswith("side_pitch"):
            out[adr] = bogie
    return out


# ---------------------------------------------------------------------------------------- array-built variants
# Array forms for jit / vmap / grad (rcast_jax.chassis.variants); validity masks in ``validate``'s order.
SWEEPABLE = dict(body_mass=(0.0, False), body_com=None, body_size=(0.0, False), side_pivot=None,
                 side_mass=(0.0, False), side_com=None, front_leg=None, middle_leg=None, rear_pivot=None,
                 rear_mass=(0.0, False), rear_com=None, rear_leg=None, leg_length=(0.0, False),
                 leg_mass=(0.0, False), wheel_radius=(0.0, False), wheel_width=(0.0, False),
                 wheel_mass=(0.0, False), track=(0.0, False), link_thickness=(0.0, False))

REASONS = (
    ("track", "leaves the two wheel sides overlapping (track <= wheels.width)"),
    ("legs.length", "puts the bogie inside the wheel (legs.length <= wheels.radius)"),
    ("rear_bogie.leg", "admits no pose with all six wheels on flat ground"),
    ("side_bogie.front_leg", "gives wheels out of order on flat ground (rear x < middle x < front x fails)"),
    ("side_bogie.middle_leg", "puts the rear and middle wheels closer than 2 * wheels.radius, so they overlap"),
    ("side_bogie.front_leg", "puts the middle and front wheels closer than 2 * wheels.radius, so they overlap"),
    ("wheels.grouser_height", "is not below wheels.radius"),
)


@dataclasses.dataclass(frozen=True)
class _Planar:
    """The planar rocker-bogie geometry of :func:`quasistatic_config` as arrays."""

    rear_wheel: object
    bogie_pivot: object
    middle_wheel: object
    front_wheel: object


def planar_equivalent_xp(cfg0, p) -> _Planar:
    """Array form of the geometry part of :func:`quasistatic_config` (walking angle from ``cfg0``)."""
    xp = xp_of(p.leg_length, p.rear_pivot)
    a = math.radians(cfg0.walking_angle_deg)
    off = xp.stack([p.leg_length * math.sin(a), -p.leg_length * math.cos(a)])
    return _Planar(rear_wheel=p.rear_pivot + p.rear_leg + off, bogie_pivot=p.side_pivot,
                   middle_wheel=p.middle_leg + off, front_wheel=p.front_leg + off)


def array_checks(cfg0, p, grouser_height):
    from rcast_jax.chassis.rocker_bogie import flat_centres_xp, wheel_spacing_checks
    r = p.wheel_radius
    _, _, ok, c = flat_centres_xp(planar_equivalent_xp(cfg0, p))
    order, rm_overlap, mf_overlap = wheel_spacing_checks(c, r)
    return (p.track <= p.wheel_width, p.leg_length <= r, ~ok, order, rm_overlap, mf_overlap,
            ~((grouser_height >= 0.0) & (grouser_height < r)))


def flat_qpos_xp(cfg0, p, layout, ground_z=0.0, rear_x=0.0, depth=0.0):
    from rcast_jax.chassis.rocker_bogie import planar_flat_qpos
    return planar_flat_qpos(planar_equivalent_xp(cfg0, p), p.wheel_radius, layout, "side_pitch", ground_z, rear_x,
                            depth)


def wheelbase_xp(cfg0, p):
    from rcast_jax.chassis.rocker_bogie import flat_centres_xp
    c = flat_centres_xp(planar_equivalent_xp(cfg0, p))[3]
    return c["front"][0] - c["rear"][0]


def total_mass_xp(cfg0, p):
    return p.body_mass + 2 * p.side_mass + p.rear_mass + 6 * (p.leg_mass + p.wheel_mass)
