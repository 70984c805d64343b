"""Body descriptions: the small builder that body files in `bodies/` use.

A body file declares a parameter table (`PARAMS`) and a function `build(p, b)` that
describes one robot for one set of parameter values `p` with the `BodyBuilder` `b`:
segments (mass, inertia, placement, joint to the parent), contact spheres with their
materials, actuators, sensors, motors, ropes and the mirror partners. The builder checks
each call and `taichi_so.model.compile_model` turns one description per env into the
arrays of a `Model` (topology shared, continuous data per env).

Frames: z up, gravity along -z. Every body frame has its origin at the body's joint;
at q = 0 a child frame is its parent frame rotated by `rot` (identity by default).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import BodyError

from .enums import (ACT_MOTOR, ACT_NONE, ACT_POSITION, ACT_SERVO_VEL, ACT_VELOCITY, JOINT_KINDS,  # noqa: F401 (B.* names)
                    JOINT_PRISMATIC, JOINT_REVOLUTE, SENSOR_BODY_ANGVEL, SENSOR_BODY_LINVEL,
                    SENSOR_BODY_LINVEL_WORLD, SENSOR_JOINT_ANGLE, SENSOR_JOINT_RATE, SENSOR_KINDS, SENSOR_MAP,
                    SHAPE_BOX, SHAPE_CAPSULE, SHAPE_SPHERE)


@dataclass
class Material:
    """LPZRobots substance: roughness (friction), slip (m/s per N), hardness, elasticity.
    `k` [N/m] and `c` [N s/m], where given, are the contact's spring and damper themselves
    (the ground's hardness and elasticity then do not enter; its roughness and slip still do):
    taichi_so.mjcf.load gives its contacts a law scaled by the robot's weight this way."""
    roughness: float = 0.8
    slip: float = 0.01
    hardness: float = 40.0
    elasticity: float = 0.5
    k: float | None = None
    c: float | None = None

    @staticmethod
    def plastic(roughness=0.8):
        return Material(roughness, 0.01, 40.0, 0.5)

    @staticmethod
    def rubber(hardness=50.0, slip=0.0):
        return Material(3.0, slip, hardness, 0.95)

    @staticmethod
    def metal(roughness=0.8):
        return Material(roughness, 0.01, 200.0, 0.8)


def contact_params(a: Material, b: Material):
    """Spring k [N/m], damper c [N s/m], friction mu, slip [m/(s N)] of one contact
    point between materials a and b (LPZRobots' formulas; docs/physics.md, "The ground and the contact materials")."""
    h1, h2 = a.hardness, b.hardness
    k = 100.0 * h1 * h2 / (h1 + h2)
    c = 50.0 * ((1.0 - a.elasticity) * h2 + (1.0 - b.elasticity) * h1) / (h1 + h2)
    if a.k is not None:
        k, c = float(a.k), float(a.c or 0.0)
    return k, c, a.roughness * b.roughness, a.slip + b.slip


def box_inertia(m, sx, sy, sz):
    return np.diag([m * (sy * sy + sz * sz) / 12, m * (sx * sx + sz * sz) / 12, m * (sx * sx + sy * sy) / 12])


def sphere_inertia(m, r):
    return np.eye(3) * (0.4 * m * r * r)


def capsule_inertia(m, r, length, axis=0):
    """Solid capsule of total mass m, radius r, cylinder length `length` along `axis`."""
    vc = np.pi * r * r * length
    vs = 4.0 / 3.0 * np.pi * r ** 3
    mc, ms = m * vc / (vc + vs), m * vs / (vc + vs)
    i_ax = mc * r * r / 2 + ms * 2 * r * r / 5
    i_tr = mc * (3 * r * r + length * length) / 12 + ms * (2 * r * r / 5 + length * length / 4 + 3 * length * r / 8)
    d = np.full(3, i_tr)
    d[axis] = i_ax
    return np.diag(d)


@dataclass
class Segment:
    name: str
    parent: int
    joint: int            # JOINT_* (ignored for the base)
    axis: np.ndarray
    anchor: np.ndarray    # joint origin in the parent frame (base: initial world position)
    rot: np.ndarray       # parent frame -> child frame at q = 0 (base: initial orientation)
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    armature: float
    q0: float             # initial joint position
    limit: tuple          # (lo, hi) or None
    spring: tuple         # (k, c, q_rest)
    actuator: dict | None = None


@dataclass
class BodySpec:
    """Everything one robot description holds, in plain numbers (one env's worth)."""
    name: str
    floating: bool
    segments: list = field(default_factory=list)
    contacts: list = field(default_factory=list)     # (segment, pos, radius, Material)
    sensors: list = field(default_factory=list)      # dicts
    motors: list = field(default_factory=list)       # segment index of the actuated joint
    ropes: list = field(default_factory=list)        # dicts
    mirrors: dict = field(default_factory=dict)      # plane -> list of (a, b) segment pairs
    sensor_names: list = field(default_factory=list)
    motor_names: list = field(default_factory=list)
    reward: dict | None = None                       # a sensor-like channel the controllers may use
    map_world: dict | None = None                    # x' = gain*y + noise instead of rigid bodies
    shapes: list = field(default_factory=list)       # (kind, segment, a, b, radius): what the renderer draws


def _vec(x, n, what):
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (n,):
        raise BodyError(f"{what}: expected {n} numbers, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise BodyError(f"{what}: values must be finite")
    return a


class BodyBuilder:
    """Collects one robot's description. Names are unique; bodies come in topological,
    breadth-first order with mirror partners adjacent among siblings (checked later)."""

    def __init__(self, name: str, source: str = "<body>"):
        self.spec = BodySpec(name=name, floating=True)
        self.source = source
        self._index: dict[str, int] = {}

    # -- segments --------------------------------------------------------------------
    def _seg(self, name):
        if name not in self._index:
            raise BodyError(f"{self.source}: unknown segment '{name}' (known: {', '.join(self._index)})")
        return self._index[name]

    def _add(self, seg: Segment):
        if seg.name in self._index:
            raise BodyError(f"{self.source}: segment '{seg.name}' defined twice")
        if not (seg.mass > 0 or seg.mass == 0 and seg.parent >= 0):
            raise BodyError(f"{self.source}: segment '{seg.name}': mass must be > 0 (massless links only "
                            f"as joint chains), got {seg.mass}")
        I = seg.inertia
        if I.shape != (3, 3) or not np.allclose(I, I.T) or np.linalg.eigvalsh(I).min() < 0:
            raise BodyError(f"{self.source}: segment '{seg.name}': inertia must be a symmetric "
                            f"positive semi-definite 3x3 matrix")
        self._index[seg.name] = len(self.spec.segments)
        self.spec.segments.append(seg)

    def base(self, name, mass, inertia, com=(0, 0, 0), pos=(0, 0, 0), rot=None, floating=True):
        if self.spec.segments:
            raise BodyError(f"{self.source}: the base must be the first segment")
        self.spec.floating = bool(floating)
        self._add(Segment(name, -1, 0, np.zeros(3), _vec(pos, 3, f"{name}.pos"),
                          np.eye(3) if rot is None else np.asarray(rot, float), float(mass),
                          _vec(com, 3, f"{name}.com"), np.asarray(inertia, float), 0.0, 0.0, None,
                          (0.0, 0.0, 0.0)))

    def link(self, name, parent, joint="revolute", axis=(0, 1, 0), anchor=(0, 0, 0), mass=0.0,
             inertia=None, com=(0, 0, 0), rot=None, armature=1e-3, q0=0.0, limit=None, spring=None):
        """Add a segment joined to `parent` by a 1-DOF joint (`revolute` or `prismatic`).
        `anchor` is in the parent frame, `axis` in the child frame (the parent frame turned by
        `rot`; the same as the parent frame when rot is None); `limit` = (lo, hi); `spring` =
        (k, c, q_rest)."""
        jt = JOINT_KINDS.get(joint)
        if jt is None:
            raise BodyError(f"{self.source}: segment '{name}': joint must be 'revolute' or 'prismatic', got '{joint}'")
        ax = _vec(axis, 3, f"{name}.axis")
        if abs(np.linalg.norm(ax) - 1.0) > 1e-12:
            raise BodyError(f"{self.source}: segment '{name}': axis must be a unit vector, got {axis}")
        if limit is not None and not (limit[0] < limit[1]):
            raise BodyError(f"{self.source}: segment '{name}': limit must be (lo, hi) with lo < hi, got {limit}")
        if armature < 0:
            raise BodyError(f"{self.source}: segment '{name}': armature must be >= 0, got {armature}")
        self._add(Segment(name, self._seg(parent), jt, ax, _vec(anchor, 3, f"{name}.anchor"),
                          np.eye(3) if rot is None else np.asarray(rot, float), float(mass),
                          _vec(com, 3, f"{name}.com"),
                          np.zeros((3, 3)) if inertia is None else np.asarray(inertia, float),
                          float(armature), float(q0), None if limit is None else (float(limit[0]), float(limit[1])),
                          (0.0, 0.0, 0.0) if spring is None else tuple(float(v) for v in spring)))

    # -- contacts, ropes ---------------------------------------------------------------
    def sphere_contact(self, segment, center, radius, material: Material, visual=True):
        """A contact sphere; drawn as a sphere unless `visual` is False (the caller draws the
        part as a capsule or box instead)."""
        if radius < 0:
            raise BodyError(f"{self.source}: contact on '{segment}': radius must be >= 0, got {radius}")
        self.spec.contacts.append((self._seg(segment), _vec(center, 3, f"{segment}.contact"), float(radius), material))
        if visual:
            self.visual_sphere(segment, center, radius)

    def capsule_contact(self, segment, p0, p1, radius, material: Material):
        """A capsule against the plane is exact with its two end spheres."""
        self.sphere_contact(segment, p0, radius, material, visual=False)
        self.sphere_contact(segment, p1, radius, material, visual=False)
        self.visual_capsule(segment, p0, p1, radius)

    def box_contact(self, segment, size, material: Material, center=(0, 0, 0)):
        """The 8 corners of a box, ordered by the signs of (x, y, z) so that any axis mirror
        maps the pairwise sum tree onto itself."""
        c = np.asarray(center, float)
        h = np.asarray(size, float) / 2
        for sz in (1, -1):
            for sx in (1, -1):
                for sy in (1, -1):
                    self.sphere_contact(segment, c + h * (sx, sy, sz), 0.0, material, visual=False)
        self.visual_box(segment, size, center)

    # -- visual geometry (drawn by taichi_so/render.py and the viewer; no physics) ------
    def visual_sphere(self, segment, center, radius):
        self._shape(SHAPE_SPHERE, segment, center, (0.0, 0.0, 0.0), radius)

    def visual_capsule(self, segment, p0, p1, radius):
        """A capsule from p0 to p1 (segment frame) of radius `radius`."""
        self._shape(SHAPE_CAPSULE, segment, p0, p1, radius)

    def visual_box(self, segment, size, center=(0, 0, 0)):
        """A box of edge lengths `size` along the segment's axes, centred at `center`."""
        size = _vec(size, 3, f"{segment}.box size")
        if np.any(size < 0):
            raise BodyError(f"{self.source}: box on '{segment}': size must be >= 0, got {tuple(size)}")
        self._shape(SHAPE_BOX, segment, center, size / 2, 0.0)

    def _shape(self, kind, segment, a, b, radius):
        if radius < 0:
            raise BodyError(f"{self.source}: shape on '{segment}': radius must be >= 0, got {radius}")
        self.spec.shapes.append((kind, self._seg(segment), _vec(a, 3, f"{segment}.shape"),
                                 _vec(b, 3, f"{segment}.shape"), float(radius)))

    def rope(self, segment, point, anchor, k, c=0.0, rest=0.0, dims=(1, 1, 1)):
        """Elastic rope from world `anchor` to `point` (segment frame); tension only;
        `dims` masks which world coordinates the rope acts in (the bungee uses z only)."""
        if k < 0 or c < 0 or rest < 0:
            raise BodyError(f"{self.source}: rope on '{segment}': k, c, rest must be >= 0")
        self.spec.ropes.append(dict(segment=self._seg(segment), point=_vec(point, 3, "rope.point"),
                                    anchor=_vec(anchor, 3, "rope.anchor"), k=float(k), c=float(c),
                                    rest=float(rest), dims=np.asarray(dims, float)))

    # -- actuators, motors, sensors ----------------------------------------------------
    def velocity_motor(self, segment, scale, cap, gain):
        """Motor command u in [-1, 1] -> target joint rate scale*u; implicit damper of
        `gain` [N m s/rad] toward it, torque capped at `cap`."""
        self._motor(segment, dict(type=ACT_VELOCITY, scale=float(scale), cap=float(cap), gain=float(gain),
                                  damp=0.0, ki=0.0, lo=0.0, hi=0.0, vmax=0.0))

    def position_servo(self, segment, lo, hi, kp, kd, cap, ki=0.0, centered=False):
        """PD(+I) servo: u -> target angle (u*hi for u>0, -u*lo for u<0; or linear over
        [lo, hi] when centered), torque capped at `cap`."""
        self._motor(segment, dict(type=ACT_POSITION, scale=1.0 if centered else 0.0, cap=float(cap),
                                  gain=float(kp), damp=float(kd), ki=float(ki), lo=float(lo), hi=float(hi), vmax=0.0))

    def servo_vel(self, segment, lo, hi, power, damp, vmax, gain):
        """LPZRobots' velocity-controlled position servo: target angle linear over [lo, hi],
        desired rate (vmax/2)*error, torque cap power*tanh(2|e|/(hi-lo) + damp)."""
        self._motor(segment, dict(type=ACT_SERVO_VEL, scale=1.0, cap=float(power), gain=float(gain),
                                  damp=float(damp), ki=0.0, lo=float(lo), hi=float(hi), vmax=float(vmax)))

    def force_motor(self, segment, lo, hi, cap, damp=0.0):
        """Force (torque) motor: u in [-1, 1] -> target torque linear over [lo, hi] (u = 0: their
        mean), minus an implicit damper `damp` [N m s/rad] on the joint rate; capped at `cap`
        (np.inf: no cap). MuJoCo's motor, velocity and general actuators without a position term."""
        if damp < 0:
            raise BodyError(f"{self.source}: motor on '{segment}': damp must be >= 0, got {damp}")
        self._motor(segment, dict(type=ACT_MOTOR, scale=1.0, cap=float(cap), gain=0.0, damp=float(damp), ki=0.0,
                                  lo=float(lo), hi=float(hi), vmax=0.0))

    def _motor(self, segment, act):
        i = self._seg(segment)
        if i == 0:
            raise BodyError(f"{self.source}: the base '{segment}' has no joint to actuate")
        seg = self.spec.segments[i]
        if seg.actuator is not None:
            raise BodyError(f"{self.source}: segment '{segment}' has two actuators")
        if act["cap"] <= 0 or act["gain"] < 0:
            raise BodyError(f"{self.source}: motor on '{segment}': cap must be > 0 and gain >= 0")
        seg.actuator = act
        self.spec.motors.append(i)
        self.spec.motor_names.append(segment)

    def _channel(self, what, kind, segment, scale, axis, center):
        if kind not in SENSOR_KINDS:
            raise BodyError(f"{self.source}: {what}: kind must be one of {sorted(SENSOR_KINDS)}, got '{kind}'")
        i = self._seg(segment)
        if SENSOR_KINDS[kind] <= SENSOR_JOINT_RATE and i == 0:
            raise BodyError(f"{self.source}: {what}: the base has no joint")
        return dict(kind=SENSOR_KINDS[kind], segment=i, scale=float(scale), axis=_vec(axis, 3, f"{what}.axis"),
                    center=float(center))

    def sensor(self, name, kind, segment, scale=1.0, axis=(1, 0, 0), center=0.0):
        """A sensor channel: kind 'joint_angle' (scale*(q - center)), 'joint_rate', 'body_angvel'
        (about the segment's own `axis`), 'body_linvel' (centre-of-mass velocity along the
        segment's `axis`) or 'body_linvel_world' (along a world axis)."""
        self.spec.sensors.append(self._channel(f"sensor '{name}'", kind, segment, scale, axis, center))
        self.spec.sensor_names.append(name)

    def reward(self, kind, segment, scale=1.0, axis=(1, 0, 0), center=0.0):
        """The body's reward signal (for reward-guided learning), any sensor kind."""
        if self.spec.reward is not None:
            raise BodyError(f"{self.source}: a body has at most one reward")
        self.spec.reward = self._channel("reward", kind, segment, scale, axis, center)

    def map_world(self, n, gain, noise, x0=0.0):
        """No rigid-body physics: n channels with x_{k+1} = gain*y_k + noise*U(-1, 1), sensed as x
        and driven by n motors (the paper's sensorimotor loop of the autistic vehicle, Eq. 2).
        The body still declares a fixed base segment, which is never simulated."""
        if self.spec.map_world is not None or self.spec.motors or self.spec.sensors:
            raise BodyError(f"{self.source}: map_world must be the only source of sensors and motors")
        if n < 1 or noise < 0:
            raise BodyError(f"{self.source}: map_world needs n >= 1 and noise >= 0")
        x0 = np.broadcast_to(np.asarray(x0, float), (int(n),)).copy()
        self.spec.map_world = dict(n=int(n), gain=float(gain), noise=float(noise), x0=x0)
        for i in range(int(n)):
            self.spec.sensors.append(dict(kind=SENSOR_MAP, segment=i, scale=1.0, axis=np.zeros(3), center=0.0))
            self.spec.sensor_names.append(f"x{i}")
            self.spec.motors.append(-1 - i)
            self.spec.motor_names.append(f"y{i}")

    # -- mirror map --------------------------------------------------------------------
    def mirror(self, plane, pairs=()):
        """Declare the mirror `plane` ('y': left-right, y -> -y; 'x': fore-aft, x -> -x) and
        its partner segments; unlisted segments map onto themselves. Joint, sensor and motor
        signs follow from the geometry and are checked by `compile_model`."""
        if plane not in ("x", "y"):
            raise BodyError(f"{self.source}: mirror plane must be 'x' or 'y', got '{plane}'")
        self.spec.mirrors[plane] = [(self._seg(a), self._seg(b)) for a, b in pairs]
