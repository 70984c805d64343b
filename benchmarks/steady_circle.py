"""Does the steady circle settle? TWOWHEELED under a constant command, in three physics.

The learning rules (ULR, PiMax, homeokinesis, DEP) all learn from perturbations dx of the
sensors; at a fixed point of the sensors every update term vanishes (issue 29, docs/twowheeled.md).
This script asks whether the physics itself keeps perturbing the loop in a steady circle:
TWOWHEELED is driven by the constant wheel command y = (0.6, 0.4) (left, right), held fixed
from t = 0 (the `external` controller with a constant action, no inner controller; no sensor
noise), from the body's start pose, and the wheel-rate sensors x = wheel rate / motor_speed
(bodies/twowheeled.py) are read once per 10 ms control period, as the controller reads them.
Over the window t in [T0, T1] after the transient (full: [20 s, 60 s]; --quick: [10 s, 20 s]):
  mean, std      of each sensor; std is taken of x - x(T0) (so that a signal that is constant
                 to the last bit gives 0, not the round-off of numpy's mean), and "std late"
                 over the window's last quarter (a decaying transient shows as late << std)
  ptp            the largest minus the smallest value in the window
  peaks          the three largest local maxima of the amplitude spectrum (numpy rfft of the
                 mean-free, linearly detrended signal under a Hann window, amplitude
                 2 |X_k| / sum(window), i.e. a sinusoid's amplitude at a bin centre), as
                 frequency [Hz]:amplitude; resolution 1/(T1 - T0), Nyquist 50 Hz (the physics'
                 faster motion is seen aliased, as the controller sees it)
  share          the top peak's share (+-3 bins) of the spectrum's power: near 1 a periodic
                 wobble, small a broadband one
  R, v           the circle: a least-squares (Kasa) circle through the trunk origin's xy path
                 over the window, and the mean horizontal speed of the trunk origin; rms is
                 the path's rms distance from that circle
  down %         the share of the window's samples in which each contact sphere (wheel left,
                 wheel right, trunk front, trunk back) is below the ground's onset (our
                 ground pushes once a sphere is contact_layer below z = 0; the MuJoCo export
                 puts its plane there), computed from the trunk pose in both engines alike
Engines (each row one env, one thread):
  ours       taichi-so at the body's default step, 10 ms (dt 0.01, substeps 1), and at
             0.05 ms (dt 0.01, substeps 200)
  MuJoCo     the body exported by taichi_so.mjcf.export("twowheeled", {"dt": h, "substeps": 1},
             contact_impedance=d), from its "start" keyframe, ctrl = mjcf.command_to_ctrl(y)
             held fixed, mj_step; the wheel joints' qvel / motor_speed, sampled every 10 ms.
             d = 0.01 is the impedance benchmarks/mujoco_rollout.py uses for this body (the
             contacts are our penalty law), d = 0.9 the export's default (MuJoCo's usual,
             mostly rigid contact). Steps: 10 ms (the exported model's own step, the body's
             default), 1 ms and 0.05 ms. A run that MuJoCo flags unstable (its bad-QACC
             warning, after which it resets the state) is reported as such, with the time
             (the end of the control period in which it happened).
Blocks: wheel_size 1.0 (the default: the trunk's end spheres are as low as the wheels and
drag) and 1.15 (the issue-29 grid's other wheel size: the trunk rests on one end sphere).
The question: does any physics keep a lasting fluctuation, well above round-off (~1e-14), in
the steady circle? (docs/steady_circle.md has the run and its reading.)

    python benchmarks/steady_circle.py                # 60 s runs, window [20, 60] s (about 80 s)
    python benchmarks/steady_circle.py --quick        # 20 s runs, window [10, 20] s (< 1 min)
    python benchmarks/steady_circle.py --markdown     # the table as Markdown
    python benchmarks/steady_circle.py --wheel-sizes 1.0 --json out.json
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

COMMAND = (0.6, 0.4)                       # (left, right): a right-hand (clockwise) circle
CONTROL_PERIOD = 0.01                      # s: the body's dt; sensors are read once per period
OURS = ((0.01, 1), (0.01, 200))            # (dt, substeps): 10 ms and 0.05 ms
MUJOCO = ((0.01, 0.01), (0.01, 0.001), (0.01, 0.00005),
          (0.9, 0.01), (0.9, 0.001), (0.9, 0.00005))      # (impedance d, step h)
WHEEL_SIZES = (1.0, 1.15)
SPAN = {False: (60.0, 20.0, 60.0), True: (20.0, 10.0, 20.0)}    # quick -> (run s, T0, T1)
CONTACT_NAMES = ("L", "R", "F", "B")      # wheel left, wheel right, trunk front, trunk back
PEAKS = 3
SHARE_BINS = 3


# -- the measures --------------------------------------------------------------------------------
def circle_fit(xy):
    """Least-squares (Kasa) circle through xy (n, 2): (radius, rms distance of the points from it)."""
    A = np.column_stack([xy[:, 0], xy[:, 1], np.ones(len(xy))])
    a, b, c = np.linalg.lstsq(A, (xy ** 2).sum(axis=1), rcond=None)[0]
    R = float(np.sqrt(max(0.0, c + a * a / 4 + b * b / 4)))
    d = np.hypot(xy[:, 0] - a / 2, xy[:, 1] - b / 2)
    return R, float(np.sqrt(np.mean((d - R) ** 2)))


def spectrum(x, period):
    """(frequencies, amplitudes, power) of one signal: mean-free, linearly detrended, Hann window."""
    n = len(x)
    t = np.arange(n)
    y = x - x[0]
    y = y - np.polyval(np.polyfit(t, y, 1), t)
    w = np.hanning(n)
    X = np.fft.rfft(y * w)
    return np.fft.rfftfreq(n, period), 2.0 * np.abs(X) / w.sum(), np.abs(X) ** 2


def peaks(f, amp, power, k=PEAKS):
    """The k largest local maxima of amp (f > 0) as [(f, amp)], and the top one's power share."""
    a = amp[1:]
    if len(a) < 3 or not np.any(a > 0):
        return [], 0.0
    is_max = np.r_[a[0] > a[1], (a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:]), a[-1] > a[-2]]
    idx = np.nonzero(is_max)[0] + 1
    idx = idx[np.argsort(amp[idx])[::-1][:k]]
    top = idx[0]
    share = float(power[max(1, top - SHARE_BINS):top + SHARE_BINS + 1].sum() / power[1:].sum())
    return [(float(f[i]), float(amp[i])) for i in idx], share


def contact_down(base_pos, base_quat, spec, layer):
    """Share of samples in which each contact sphere is below the ground's onset z = -layer."""
    w, x, y, z = np.moveaxis(base_quat, -1, 0)
    R = np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                  np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                  np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)
    out = []
    for seg, cpos, r, _ in spec.contacts:
        if seg == 0:
            local = np.asarray(cpos, float)
        else:       # a wheel: its sphere sits at its joint (the segment's origin), which does not move
            s = spec.segments[seg]
            if s.parent != 0 or np.any(np.asarray(cpos) != 0):
                raise ValueError("contact_down: only spheres on the trunk or centred on a wheel")
            local = np.asarray(s.anchor, float)
        zc = base_pos[:, 2] + R[:, 2, :] @ local
        out.append(float(np.mean(zc - r < -layer)))
    return out


def measure(t, x, base_pos, base_vel, base_quat, spec, layer, t0, t1):
    """Every measure of one run over the window [t0, t1] (module docstring)."""
    w = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    xw = x[w]
    dx = xw - xw[0]
    late = xw[-max(2, len(xw) // 4):]
    sensors = []
    for c in range(x.shape[1]):
        f, amp, power = spectrum(xw[:, c], CONTROL_PERIOD)
        pk, share = peaks(f, amp, power)
        sensors.append(dict(mean=float(xw[:, c].mean()), std=float(dx[:, c].std()),
                            std_late=float((late[:, c] - late[0, c]).std()), ptp=float(np.ptp(xw[:, c])),
                            peaks=pk, share=share))
    R, rms = circle_fit(base_pos[w, :2])
    return dict(radius=R, path_rms=rms, speed=float(np.linalg.norm(base_vel[w, :2], axis=1).mean()),
                down=contact_down(base_pos[w], base_quat[w], spec, layer), sensors=sensors, samples=int(w.sum()))


# -- the engines ---------------------------------------------------------------------------------
def ours(wheel_size, dt, substeps, seconds, t0, t1):
    import taichi_so as ts
    from taichi_so import mjcf
    from taichi_so.controllers import External
    ts.runtime.init(arch="cpu", threads=1)
    _, p, spec = mjcf.describe("twowheeled", {"wheel_size": wheel_size})
    sim = ts.Simulation("twowheeled", envs=1, controller=External(),
                        params={"wheel_size": wheel_size, "dt": dt, "substeps": substeps, "noise": 0.0})
    sim.set_action(np.array([COMMAND]))
    start = time.perf_counter()
    out = sim.run(seconds=seconds, record=("base", "sensors", "motors"))
    wall = time.perf_counter() - start
    if not np.all(out["y"][:, 0] == np.array(COMMAND)):
        raise RuntimeError("ours: the motor command was not the constant one")
    row = measure(out["time"], out["x"][:, 0], out["base_pos"][:, 0], out["base_vel"][:, 0],
                  out["base_quat"][:, 0], spec, p["contact_layer"], t0, t1)
    row.update(engine="taichi-so", step=dt / substeps, impedance=None, stable=not sim.diverged, unstable_at=None,
               wall=wall)
    sim.close()
    return row


def mujoco_run(wheel_size, d_imp, h, seconds, t0, t1):
    import mujoco
    from taichi_so import mjcf
    _, p, spec = mjcf.describe("twowheeled", {"wheel_size": wheel_size})
    xml = mjcf.export("twowheeled", {"wheel_size": wheel_size, "dt": h, "substeps": 1}, contact_impedance=d_imp)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    dofs = [int(m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, spec.segments[s["segment"]].name)])
            for s in spec.sensors]
    scale = np.array([s["scale"] for s in spec.sensors])
    d.ctrl[:] = mjcf.command_to_ctrl(spec, np.array(COMMAND))
    n_sub = max(1, int(round(CONTROL_PERIOD / m.opt.timestep)))
    periods = int(round(seconds / CONTROL_PERIOD))
    x, pos, vel, quat = (np.empty((periods, k)) for k in (len(dofs), 3, 3, 4))
    bad = mujoco.mjtWarning.mjWARN_BADQACC
    unstable_at = None
    start = time.perf_counter()
    for k in range(periods):
        mujoco.mj_step(m, d, nstep=n_sub)
        if d.warning[bad].number > 0 or not np.all(np.isfinite(d.qpos)):
            unstable_at = (k + 1) * CONTROL_PERIOD       # within the control period ending here
            break
        x[k], pos[k], vel[k], quat[k] = d.qvel[dofs] * scale, d.qpos[:3], d.qvel[:3], d.qpos[3:7]
    wall = time.perf_counter() - start
    row = dict(engine="MuJoCo", step=float(m.opt.timestep), impedance=d_imp, stable=unstable_at is None,
               unstable_at=unstable_at, wall=wall)
    if unstable_at is None:
        t = CONTROL_PERIOD * np.arange(1, periods + 1)
        row.update(measure(t, x, pos, vel, quat, spec, p["contact_layer"], t0, t1))
    return row


# -- the table -----------------------------------------------------------------------------------
def _g(v, digits=3):
    return "0" if v == 0 else f"{v:.{digits}g}"


def table(blocks, markdown=False):
    head = ["wheel", "engine", "step", "d", "R [m]", "v [m/s]", "rms [m]", "down % L/R/F/B", "sensor", "mean",
            "std", "std late", "ptp", "peaks f[Hz]:amp", "share"]
    rows = []
    for ws, runs in blocks:
        for r in runs:
            d = "" if r["impedance"] is None else f"{r['impedance']:g}"
            base = [f"{ws:g}", r["engine"], f"{r['step'] * 1e3:g} ms", d]
            if not r["stable"]:
                why = f"unstable by t = {r['unstable_at']:.3g} s (MuJoCo's bad-QACC warning and reset)"
                rows.append(base + [why] + [""] * 10)
                continue
            circle = [f"{r['radius']:.4g}", f"{r['speed']:.4g}", _g(r["path_rms"], 2),
                      "/".join(f"{100 * v:.0f}" for v in r["down"])]
            for c, s in enumerate(r["sensors"]):
                pk = " ".join(f"{f:.3g}:{_g(a, 2)}" for f, a in s["peaks"]) or "none (constant)"
                rows.append((base + circle if c == 0 else [""] * 8) +
                            [("x_L", "x_R")[c], f"{s['mean']:.6f}", _g(s["std"], 2), _g(s["std_late"], 2),
                             _g(s["ptp"], 2), pk, f"{s['share']:.2f}" if s["peaks"] else ""])
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines)
    width = [max(len(h), *(len(r[i]) for r in rows if len(r) > i and not r[i].startswith("unstable")))
             for i, h in enumerate(head)]
    fmt = lambda r: "  ".join(c.ljust(w) if i < len(r) else "" for i, (c, w) in enumerate(zip(r, width)))  # noqa: E731
    out = [fmt(head), "  ".join("-" * w for w in width)]
    for r in rows:
        out.append("  ".join(r[:5]) if r[4].startswith("unstable") else fmt(r))
    return "\n".join(line.rstrip() for line in out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 s runs, window [10, 20] s")
    ap.add_argument("--wheel-sizes", type=float, nargs="+", default=list(WHEEL_SIZES))
    ap.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    ap.add_argument("--json", type=str, default=None, help="also write the rows to this JSON file")
    a = ap.parse_args(argv)
    seconds, t0, t1 = SPAN[a.quick]
    import mujoco
    start = time.perf_counter()
    blocks = []
    for ws in a.wheel_sizes:
        runs = [ours(ws, dt, n, seconds, t0, t1) for dt, n in OURS]
        runs += [mujoco_run(ws, d_imp, h, seconds, t0, t1) for d_imp, h in MUJOCO]
        blocks.append((ws, runs))
    total = time.perf_counter() - start
    print(f"TWOWHEELED, constant command y = {COMMAND} (left, right), no noise, one env per row; "
          f"{seconds:g} s runs, window t in [{t0:g}, {t1:g}] s, sensors x = wheel rate / motor_speed every "
          f"{CONTROL_PERIOD * 1e3:g} ms; MuJoCo {mujoco.__version__}")
    print(table(blocks, a.markdown))
    print(f"d: MuJoCo contact impedance of the export. std of x - x(T0); std late: last quarter of the window; "
          f"peaks: spectrum's largest local maxima (Hann, linear detrend); share: top peak's power share. "
          f"down %: samples with the sphere below the ground's onset (L/R wheel, F/B trunk end).")
    print("wall s per row: " + "; ".join(f"{ws:g}/{r['engine']}/{r['step'] * 1e3:g}ms"
                                          f"{'' if r['impedance'] is None else '/d' + format(r['impedance'], 'g')} "
                                          f"{r['wall']:.1f}" for ws, runs in blocks for r in runs)
          + f"; total {total:.0f} s (taichi-so compiles included)")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(dict(command=COMMAND, seconds=seconds, window=(t0, t1), quick=a.quick,
                           blocks=[dict(wheel_size=ws, runs=runs) for ws, runs in blocks]), fh, indent=1)


if __name__ == "__main__":
    main()
