"""Every array of a batch, declared once (in the spirit of MuJoCo's mjxmacro tables). The field
allocation (kernels/fields.py), the model upload, reset, snapshot and restore (simulation.py)
and the record layout are all derived from the tables here; a compiled model whose arrays do
not match MODEL_ARRAYS is an error at start-up.

ARRAYS rows: (group, name, dtype, shape, source).
  group   model (constant per batch), state (the trajectory), io (controller input/output and
          the record buffer), scratch (recomputed every substep)
  dtype   i32, u32, f64, vec3, vec4, vec6, mat3, mat6, sym6 (kernels/spatial.py), totals (kernels/momentum.totals_t)
  shape   size symbols after the env axis: nb segments, nc contact spheres, ns sensors, nm motors,
          nr ropes, map (map-world channels), slots / channels (the record buffer); () one
          value per env. A size of 0 allocates 1 (Taichi has no empty dense).
  source  where the values come from:
          topology  shared by all envs (no env axis): the Model attribute of that name
          model     per env, compiled by model.compile_model into Model.arrays[name]
          run       per env: the run parameter of that name
          derived   per env: computed by Simulation._upload_model (total_mass, massless, noise_steps)
          reset     state or io: set by Simulation._reset_state, from INITIAL or zero
          seed      state: the env's RNG seed
          work      scratch: written by the kernels only
A controller's own arrays are declared the same way, in its kernel's table (kernels/learning.py
ARRAYS, PIMAX_ARRAYS, HOMEOKINESIS_ARRAYS; kernels/dep.py ARRAYS; LinearKernel.ARRAYS) and
allocated from it by kernels/matvec.allocate.
Model.shapes (the visual geometry of taichi_so/scene.py) is host-only: no kernel reads it, so
it is not in these tables.
The record row of one env and slot: RECORD_BASE's channels, then the controller's
(Controller.record_layout); record_offsets() gives the offsets that both the kernel's record
writer and Simulation's reader use.
"""
from __future__ import annotations

from .errors import BodyError

MODEL, STATE, IO, SCRATCH = "model", "state", "io", "scratch"

ARRAYS = (
    # -- Model: shared topology
    *[(MODEL, name, "i32", (n,), "topology") for name, n in (
        ("parent", "nb"), ("jtype", "nb"), ("child_start", "nb"), ("child_count", "nb"), ("contact_start", "nb"),
        ("contact_count", "nb"), ("act_type", "nb"), ("has_limit", "nb"), ("motor_joint", "nm"),
        ("sensor_kind", "ns"), ("sensor_seg", "ns"), ("rope_seg", "nr"))],
    # -- Model: per env, from the compiler
    *[(MODEL, name, "f64", ("nb",), "model") for name in (
        "mass", "armature", "limit_lo", "limit_hi", "spring_k", "spring_c", "spring_q0", "act_scale", "act_cap",
        "act_gain", "act_damp", "act_ki", "act_vmax", "act_center", "act_halfwidth", "act_lo", "act_hi")],
    *[(MODEL, name, "vec3", ("nb",), "model") for name in ("joint_axis", "joint_anchor", "com")],
    (MODEL, "joint_rot", "mat3", ("nb",), "model"),
    (MODEL, "inertia", "mat3", ("nb",), "model"),
    (MODEL, "contact_pos", "vec3", ("nc",), "model"),
    *[(MODEL, name, "f64", ("nc",), "model") for name in (
        "contact_radius", "contact_k", "contact_c", "contact_mu", "contact_slip")],
    (MODEL, "sensor_scale", "f64", ("ns",), "model"),
    (MODEL, "sensor_center", "f64", ("ns",), "model"),
    (MODEL, "sensor_axis", "vec3", ("ns",), "model"),
    *[(MODEL, name, "vec3", ("nr",), "model") for name in ("rope_point", "rope_anchor", "rope_dims")],
    *[(MODEL, name, "f64", ("nr",), "model") for name in ("rope_k", "rope_c", "rope_rest")],
    *[(MODEL, name, "f64", (), "model") for name in ("map_gain", "map_noise", "reward_scale", "reward_center")],
    (MODEL, "reward_axis", "vec3", (), "model"),
    # -- Model: per env, run parameters and what is derived from them
    *[(MODEL, name, "f64", (), "run") for name in (
        "gravity", "noise", "noise_tau", "noise_after", "noise_after_tau", "contact_layer", "slip_min",
        "contact_implicit", "servo_rate_theta", "momentum_projection", "limit_k", "limit_c")],
    (MODEL, "total_mass", "f64", (), "derived"),
    (MODEL, "massless", "i32", ("nb",), "derived"),        # 1: mass and rotational inertia 0 (a joint frame)
    (MODEL, "noise_steps", "i32", (), "derived"),
    # -- State: the only data that defines the trajectory
    (STATE, "base_pos", "vec3", (), "reset"),
    (STATE, "base_quat", "vec4", (), "reset"),
    (STATE, "base_vel", "vec6", (), "reset"),
    (STATE, "q", "f64", ("nb",), "reset"),
    (STATE, "qd", "f64", ("nb",), "reset"),
    (STATE, "servo_i", "f64", ("nb",), "reset"),
    (STATE, "a", "vec6", ("nb",), "reset"),             # body accelerations of the last step (kernels/aba.py)
    (STATE, "noise_m", "f64", ("ns",), "reset"),
    (STATE, "step", "i32", (), "reset"),
    (STATE, "seed", "u32", (), "seed"),
    (STATE, "frozen", "i32", (), "reset"),
    (STATE, "diverged_step", "i32", (), "reset"),
    (STATE, "world_x", "f64", ("map",), "reset"),      # the state of a map world
    # -- IO: controller input and output, joint targets, the reward, the record buffer
    (IO, "x", "f64", ("ns",), "reset"),
    (IO, "y", "f64", ("nm",), "reset"),
    (IO, "target", "f64", ("nb",), "reset"),
    (IO, "reward", "f64", (), "work"),
    (IO, "rec", "f64", ("slots", "channels"), "work"),
    # -- Scratch
    (SCRATCH, "R", "mat3", ("nb",), "work"),
    (SCRATCH, "p", "vec3", ("nb",), "work"),
    (SCRATCH, "com_w", "vec3", ("nb",), "work"),
    *[(SCRATCH, name, "vec6", ("nb",), "work") for name in ("S", "v", "c", "pA", "pa", "U", "fext")],
    (SCRATCH, "IA", "sym6", ("nb",), "work"),         # symmetric 6x6 inertias by their lower triangles
    (SCRATCH, "Ia", "sym6", ("nb",), "work"),
    *[(SCRATCH, name, "f64", ("nb",), "work") for name in ("D", "u", "tau", "dimp", "qdd", "act_tau", "act_dimp",
                                                           "act_cap")],
    (SCRATCH, "impeded", "i32", ("nb",), "work"),       # 1: IA carries contact impedance, 2: a rope too (forces.py)
    (SCRATCH, "mom", "totals", ("nb",), "work"),        # per-body momentum terms (kernels/momentum.py)
    (SCRATCH, "ext", "vec6", ("nb",), "work"),          # per-body contact and rope wrench on the step (momentum.py)
    (SCRATCH, "wc", "vec6", ("nc",), "work"),
    (SCRATCH, "wcI", "sym6", ("nc",), "work"),          # contact impedances h J^T B J (kernels/forces.py)
)

# state arrays whose reset value is a compiled model array (the others reset to zero)
INITIAL = {"base_pos": "base_pos0", "base_quat": "base_quat0", "q": "q0", "world_x": "map_x0"}

# the engine's channels of a record row, in order: name, size symbol or number, record group
RECORD_BASE = (("base_pos", 3, "base"), ("base_quat", 4, "base"), ("base_vel", 3, "base"), ("base_angvel", 3, "base"),
               ("q", "nj", "joints"), ("qd", "nj", "joints"), ("x", "ns", "sensors"), ("y", "nm", "motors"))


def rows(group=None, source=None):
    return [r for r in ARRAYS if (group is None or r[0] == group) and (source is None or r[4] == source)]


def names(group=None, source=None):
    return tuple(r[1] for r in rows(group, source))


STATE_ARRAYS = names(STATE)
IO_SNAPSHOT = names(IO, "reset")      # the io arrays a snapshot holds (zero at a reset)
MODEL_ARRAYS = names(MODEL, "model")


def record_groups():
    """Record group -> the engine's channel names in it (the controller's group is its own)."""
    out = {}
    for name, _, group in RECORD_BASE:
        out.setdefault(group, []).append(name)
    return out


def record_offsets(nb, ns, nm):
    """[(name, offset, size)] of RECORD_BASE for a model; the controller's channels start at
    the returned total."""
    size = {"nj": nb - 1, "ns": ns, "nm": nm}
    out, o = [], 0
    for name, n, _ in RECORD_BASE:
        n = size[n] if isinstance(n, str) else n
        out.append((name, o, n))
        o += n
    return out, o


def check_model(model, source):
    """The compiled arrays are exactly the declared ones (plus INITIAL's reset values)."""
    have, want = set(model.arrays), set(MODEL_ARRAYS) | set(INITIAL.values())
    if have != want:
        extra, missing = sorted(have - want), sorted(want - have)
        raise BodyError(f"{source}: compiled model arrays do not match taichi_so/arrays.py: "
                        f"undeclared {extra or 'none'}, missing {missing or 'none'}")
    for n in names(MODEL, "topology"):
        if not hasattr(model, n):
            raise BodyError(f"{source}: the model has no topology array '{n}' (taichi_so/arrays.py)")


def check_table(table=ARRAYS):
    """Each (group, name) once, known dtypes, sizes and sources."""
    seen = set()
    dtypes = {"i32", "u32", "f64", "vec3", "vec4", "vec6", "mat3", "mat6", "sym6", "totals"}
    sizes = {"nb", "nc", "ns", "nm", "nr", "map", "slots", "channels"}
    sources = {"topology", "model", "run", "derived", "reset", "seed", "work"}
    for group, name, dtype, shape, src in table:
        if dtype not in dtypes or not set(shape) <= sizes or src not in sources:
            raise RuntimeError(f"taichi_so/arrays.py: {group} array '{name}': unknown dtype, size or source")
        key = (group, name)
        if key in seen:
            raise RuntimeError(f"taichi_so/arrays.py: {group} array '{name}' is declared twice")
        seen.add(key)


check_table()
