"""Fig. 3: TWOWHEELED on the elastic ground for wheel sizes 1 and 1.2 — sinking depth at rest,
and the trunk's inclination and ground clearance while driving a curve.

Four envs in one batch: wheel size 1.0 and 1.2, each at rest (no command) and driving the
SO(2) circle (C = rho R(alpha), h = 0.2, a short noise kick). Measured, not fitted:
  sink       wheel radius minus the wheel-centre height at rest, against the ground formula
             m g / (2 k) + 1 mm surface layer (k = 100 H1 H2 / (H1 + H2), both wheels loaded)
  pitch/roll the trunk's inclination about its lateral / forward axis while circling
  clearance  the lowest point of the trunk capsule above the ground (< 0: it touches and drags)
  touchdown  the pitch at which a capsule end reaches the ground, sin(theta) = size - 1 - 4 sink
Prints the numbers and saves them to figures/out/fig3_elastic_ground.json next to the PNG.

    python figures/fig3_elastic_ground.py [--smoke] [--out DIR]
"""
import os

import numpy as np

import taichi_so as ts
from taichi_so.metrics import rotation_matrices
from taichi_so.figures import _cli
from taichi_so.bodies.twowheeled import TRUNK_CYLINDER, TRUNK_RADIUS

SIZES = (1.0, 1.2)
G = 9.81


def axes(quat):
    """Forward (body x) and lateral (body y) axes in the world, from (w, x, y, z) quaternions."""
    R = rotation_matrices(quat)
    return R[..., :, 0], R[..., :, 1]


def measure(seconds):
    ws = np.array([SIZES[0], SIZES[1], SIZES[0], SIZES[1]])
    drive = np.array([0.0, 0.0, 1.0, 1.0])
    sim = ts.Simulation("twowheeled", envs=4, seed=1, controller="so2",
                        params={"wheel_size": ws, "h0": 0.2 * drive, "noise": 0.05 * drive, "noise_seconds": 1.0})
    out = sim.run(seconds=seconds, record=("base", "sensors"), record_every=5)
    t, pos, quat = out["time"], out["base_pos"], out["base_quat"]
    fwd, lat = axes(quat)
    pitch, roll = np.degrees(np.arcsin(fwd[..., 2])), np.degrees(np.arcsin(lat[..., 2]))
    half_cyl, r_trunk = TRUNK_CYLINDER / 2, TRUNK_RADIUS
    clearance = pos[..., 2] - half_cyl * np.abs(fwd[..., 2]) - r_trunk
    late = t > 0.75 * seconds          # on the settled circle
    m = sim.model                      # each wheel carries half the weight on its contact spring
    owner = np.repeat(np.arange(m.nb), m.contact_count)
    wheel = next(j for j, b in enumerate(owner) if m.segment_names[b].startswith("wheel"))
    mass, k, layer = m.total_mass(), m.arrays["contact_k"][:, wheel], sim.params["contact_layer"]
    res = {"seconds": seconds, "wheel_sizes": list(SIZES), "rest": {}, "driving": {}}
    for i, size in enumerate(SIZES):
        r = 0.25 * size
        res["rest"][str(size)] = dict(sink_mm=1e3 * (r - pos[-1, i, 2]),
                                      formula_mm=1e3 * (mass[i] * G / 2 / k[i] + layer[i]),
                                      trunk_clearance_mm=1e3 * clearance[-1, i])
        e = i + 2
        sink = r - pos[-1, i, 2]
        # the trunk's end sphere (radius r_trunk, half_cyl from the axle) reaches the ground when
        # the axle height r - sink minus half_cyl sin(pitch) is r_trunk
        touch = (r - sink - r_trunk) / half_cyl
        res["driving"][str(size)] = dict(
            touchdown_pitch_deg=float(np.degrees(np.arcsin(touch))) if touch > 0 else 0.0,
            speed_m_s=float(np.linalg.norm(out["base_vel"][late, e, :2], axis=-1).mean()),
            pitch_deg_mean=float(pitch[late, e].mean()), pitch_deg_max=float(np.abs(pitch[late, e]).max()),
            roll_deg_mean=float(roll[late, e].mean()), roll_deg_max=float(np.abs(roll[late, e]).max()),
            min_clearance_mm=float(1e3 * clearance[late, e].min()),
            trunk_touches=bool(clearance[late, e].min() < 0.0))
    return res, dict(t=t, pitch=pitch, roll=roll, clearance=clearance, pos=pos)


def plot(res, ser, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from taichi_so.plots import save_figure

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.3))
    sinks = [res["rest"][str(s)]["sink_mm"] for s in SIZES]
    ax[0].bar([str(s) for s in SIZES], sinks, color=["tab:orange", "tab:blue"])
    ax[0].axhline(res["rest"][str(SIZES[0])]["formula_mm"], color="k", ls="--", label="m g / (2k) + 1 mm")
    ax[0].set(xlabel="wheel size", ylabel="wheel sink at rest [mm]", title="sinking into the elastic ground")
    ax[0].legend(fontsize=8)
    for i, size in enumerate(SIZES):
        ax[1].plot(ser["t"], ser["pitch"][:, i + 2], label=f"pitch, size {size}")
        ax[1].plot(ser["t"], ser["roll"][:, i + 2], ls="--", label=f"roll, size {size}")
        ax[2].plot(ser["t"], 1e3 * ser["clearance"][:, i + 2], label=f"size {size}")
    ax[1].set(xlabel="t [s]", ylabel="trunk inclination [deg]", title="inclination while driving the circle")
    ax[1].legend(fontsize=7)
    ax[2].axhline(0, color="k", lw=0.8)
    ax[2].set(xlabel="t [s]", ylabel="trunk clearance [mm]", title="lowest trunk point above ground (< 0: drags)")
    ax[2].legend(fontsize=8)
    return save_figure(fig, path)


def main(argv=None):
    args = _cli.parser(__doc__, smoke="a few seconds, for the tests").parse_args(argv)
    res, ser = measure(45.0 if args.smoke else 60.0)
    os.makedirs(args.out, exist_ok=True)
    plot(res, ser, os.path.join(args.out, "fig3_elastic_ground.png"))
    return _cli.finish(args.out, "fig3_elastic_ground", res, print_json=True)


if __name__ == "__main__":
    main()
