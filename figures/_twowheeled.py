"""What the TWOWHEELED figure scripts (Figs. 4-7, the wheel-size sweep) share: the paper's
setting, one batched run of several conditions x seeds, the pattern measurements of each env,
trajectory panels and the JSON output.

The setting (SETTING) is the paper's where it says something and LPZRobots' defaults where it
does not (controller_spec.md sections 0.2, 8, 9; robots_spec.md section 1):
  controller   ULR (Eqs. 7-11), delta x = the change of the sensor values in one control step
               (the paper's footnote 2), beta = 1.5 (the paper: beta > 1), forward model learned
               with eps_A = 0.1, A = I, S = 0 at the start, no update clipping or damping.
               The paper leaves open what delta x_{t+1} of Eq. 10 is; each figure runs both
               readings (READINGS): 'measured', the next measured sensor change (delta_x = 0),
               and 'propagated', delta x carried one step forward through the model,
               L delta x + xi (delta_x = 2, as in LPZRobots' PiMax; docs/learning.md)
  eps          0.001 (Figs. 4 right, 5, 6, 7); Fig. 4 left uses eps > 0.01
  c_init       1.0 ("C = c I with c close to 1", footnote 6); Fig. 7 uses its caption's 1.2
  timing       dt = 0.01 s control period (LPZRobots simstepsize 0.01, controlinterval 1),
               10 physics substeps
  noise        0.1 white uniform sensor noise (LPZRobots' default strength); coloured noise
               (LPZRobots ColorUniformNoise, tau 0.1) is a variant in Fig. 4
Each condition runs SEEDS envs that differ only in their noise seed; env s of every
condition uses the same seed, so conditions start from the same noise ("the same start").
Nothing here is tuned to a figure: the thresholds of the labels are metrics.THRESHOLDS.
"""
from __future__ import annotations

import json
import os
import time

import numpy as np

import taichi_so as ts
from taichi_so import metrics

SETTING = dict(eps=0.001, c_init=1.0, beta=1.5, eps_A=0.1, noise=0.1, noise_tau=1.0, dt=0.01, substeps=10,
               delta_x=0)
READINGS = {"measured": dict(delta_x=0), "propagated": dict(delta_x=2)}
SEEDS = 16
SECONDS = 3600.0
LATE = 1.0 / 3.0          # the analysis window: the last third of the run
RECORD_DT = 0.2           # s between records in the analysis window (1 s before it)
SMOKE = dict(seeds=2, seconds=30.0)


def add_args(ap):
    ap.add_argument("--smoke", action="store_true", help="a few seconds and 2 seeds, for the tests")
    ap.add_argument("--seeds", type=int, default=None, help=f"seeds per condition (default {SEEDS})")
    ap.add_argument("--seconds", type=float, default=None, help=f"simulated seconds (default {SECONDS:g})")
    ap.add_argument("--seed", type=int, default=1, help="base seed of the noise")
    ap.add_argument("--out", default=os.path.join("figures", "out"))


def sizes(args):
    seeds = args.seeds if args.seeds is not None else SMOKE["seeds"] if args.smoke else SEEDS
    seconds = args.seconds if args.seconds is not None else SMOKE["seconds"] if args.smoke else SECONDS
    if seeds < 1 or not seconds > 0:
        raise SystemExit(f"taichi-so figure: --seeds must be >= 1 and --seconds > 0, got {seeds} and {seconds:g}")
    return seeds, seconds


def batch(conditions, seeds, seed=1, controller="ulr"):
    """A Simulation of len(conditions) x seeds envs; env c*seeds + s runs condition c with
    noise seed s. Each condition is a dict of parameters over SETTING."""
    from taichi_so.controllers import LEARNING_PARAMS

    setting = SETTING if controller == "ulr" else {k: v for k, v in SETTING.items() if k not in LEARNING_PARAMS}
    names = sorted({k for c in conditions for k in c} | set(setting))
    params = {}
    for k in names:
        vals = [c[k] if k in c else setting[k] if k in setting else _default(k, controller) for c in conditions]
        params[k] = np.repeat(np.asarray(vals, dtype=float), seeds)
    for k in ("dt", "substeps"):
        params[k] = params[k][0]
    env_seed = np.tile(ts.env_seeds(seed, seeds), len(conditions))
    return ts.Simulation("twowheeled", envs=len(conditions) * seeds, seed=env_seed, controller=controller,
                         params=params)


def _default(name, controller):
    from taichi_so import bodies, controllers
    from taichi_so.params import RUN_PARAMS

    for table in (bodies.get("twowheeled").PARAMS, RUN_PARAMS, controllers.make(controller).PARAMS):
        if name in table:
            return table[name].default
    raise ValueError(f"unknown parameter '{name}'")


def run(sim, seconds, late=LATE, record_dt=RECORD_DT, coarse_dt=1.0):
    """Run `seconds`, recording every coarse_dt before the analysis window and every record_dt in
    it; returns (out, window_start_index). Recording does not change the trajectory."""
    t0 = time.time()
    first = int(round(seconds * (1 - late) / sim.dt))
    total = int(round(seconds / sim.dt))
    rec = ("base", "sensors", "controller")
    every = max(1, int(round(coarse_dt / sim.dt)))
    a = sim.run(steps=first - first % every, record=rec, record_every=every)
    every2 = max(1, int(round(record_dt / sim.dt)))
    rest = total - sim.step_count
    b = sim.run(steps=rest - rest % every2, record=rec, record_every=every2)
    out = {k: np.concatenate([a[k], b[k]]) for k in a}
    print(f"# {sim.envs} envs x {seconds:g} s simulated in {time.time() - t0:.0f} s wall", flush=True)
    return out, len(a["time"])


def controller_structure(C):
    """Per env, time-averaged over C (time, env, 2, 2): so2_index, rotation_angle, rho =
    ||C|| / sqrt 2, and the symmetric and antisymmetric parts of the off-diagonal,
    (C12 + C21) / 2 and (C21 - C12) / 2 (SO(2): the symmetric part vanishes)."""
    return dict(so2_index=metrics.so2_index(C), rotation_angle=metrics.rotation_angle(C).mean(axis=0),
                rho=(np.sqrt((C ** 2).sum(axis=(-1, -2))) / np.sqrt(2)).mean(axis=0),
                off_diagonal_symmetric=0.5 * (C[..., 0, 1] + C[..., 1, 0]).mean(axis=0),
                off_diagonal_antisymmetric=0.5 * (C[..., 1, 0] - C[..., 0, 1]).mean(axis=0))


def structure_medians(res, idx):
    """Medians of controller_structure over the envs idx, with the sizes of the signed parts
    (their signs differ from seed to seed)."""
    med = {k: float(np.nanmedian(np.asarray(res[k], dtype=float)[idx]))
           for k in ("so2_index", "rotation_angle", "rho", "off_diagonal_symmetric", "off_diagonal_antisymmetric")}
    for k in ("rotation_angle", "off_diagonal_symmetric", "off_diagonal_antisymmetric"):
        med["abs_" + k] = float(np.nanmedian(np.abs(np.asarray(res[k], dtype=float)[idx])))
    return med


def measure(out, start):
    """Per-env numbers and labels of the window out[start:] (see metrics.classify)."""
    w = slice(start, None)
    t = out["time"][w]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    labels, m = metrics.classify(out["base_pos"][w, :, :2], metrics.motion(out["base_vel"][w], out["base_angvel"][w]), dt)
    res = dict(label=labels, **{k: np.asarray(v) for k, v in m.items()})
    if "C" in out and out["C"].shape[-2:] == (2, 2):
        C = out["C"][w]
        res.update(controller_structure(C))
        res["C_mean"] = C.mean(axis=0)
        res["h_mean"] = out["h"][w].mean(axis=0)
        x = metrics.smooth(out["x"][w], round(1.0 / dt))
        res["sensor_periodicity"] = metrics.periodicity(x, int(1.0 / dt), min(int(60 / dt), len(x) // 2 - 2))[0]
    return res


SO2_INDEX_MAX, ALPHA_MIN, RHO_MIN = 0.1, 0.05, 0.5


def so2_test(res):
    """Fig. 5's claim per env: C nearly a scaled rotation rho R(alpha) (so2_index < SO2_INDEX_MAX)
    that really rotates (|alpha| > ALPHA_MIN rad; c I has alpha = 0) and acts (rho > RHO_MIN)."""
    return (res["so2_index"] < SO2_INDEX_MAX) & (np.abs(res["rotation_angle"]) > ALPHA_MIN) & (res["rho"] > RHO_MIN)


def condition_summary(res, envs, seeds):
    """Label counts and median numbers of the envs envs (a slice or index list)."""
    idx = np.arange(len(res["label"]))[envs]
    labels = [res["label"][i] for i in idx]
    counts = {lab: labels.count(lab) for lab in metrics.LABELS if lab in labels}
    med = {}
    for k in ("speed", "turn_rate", "periodicity", "period", "recurrence", "elongation", "extent",
              "sensor_periodicity"):
        if k in res:
            med[k] = float(np.nanmedian(np.asarray(res[k], dtype=float)[idx]))
    if "so2_index" in res:
        med.update(structure_medians(res, idx))
    out = dict(seeds=int(len(idx)), labels=counts, median=med)
    if "C_mean" in res:
        out["C_mean_env0"] = np.round(res["C_mean"][idx[0]], 4).tolist()
        out["h_mean_env0"] = np.round(res["h_mean"][idx[0]], 4).tolist()
    return out


def per_env(res, idx):
    keys = [k for k in ("speed", "turn_rate", "periodicity", "period", "recurrence", "elongation", "extent",
                        "so2_index", "rotation_angle", "rho") if k in res]
    return [dict(env=int(i), label=res["label"][i], **{k: round(float(res[k][i]), 4) for k in keys}) for i in idx]


def fraction(res, idx, labels):
    idx = list(np.arange(len(res["label"]))[idx])
    hit = sum(res["label"][i] in labels for i in idx)
    return dict(holds=int(hit), of=len(idx), fraction=round(hit / max(len(idx), 1), 3))


def verdict(frac, majority=0.5):
    """The plain statement the scripts print for a claim."""
    f = frac["fraction"]
    if f > majority:
        return f"reproduced in {frac['holds']} of {frac['of']} seeds"
    if f > 0:
        return f"NOT reproduced as the rule: holds in only {frac['holds']} of {frac['of']} seeds"
    return f"NOT reproduced: holds in 0 of {frac['of']} seeds"


def plot_path(ax, xy, title, start=None, mark_window=True):
    ax.plot(xy[:, 0], xy[:, 1], lw=0.5, color="tab:gray" if start else "tab:blue")
    if start is not None:
        ax.plot(xy[start:, 0], xy[start:, 1], lw=0.6, color="tab:blue")
    ax.plot(*xy[0], "go", ms=4)
    ax.plot(*xy[-1], "rs", ms=4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def label_bars(ax, conditions, keys=None, title="pattern of the last third (blue in the paths)"):
    """Stacked bars of the label counts of each condition (condition_summary's 'labels')."""
    keys = list(conditions) if keys is None else keys
    labs = sorted({lab for k in keys for lab in conditions[k]["labels"]})
    bottom = np.zeros(len(keys))
    for lab in labs:
        n = np.array([conditions[k]["labels"].get(lab, 0) for k in keys])
        ax.bar(range(len(keys)), n, bottom=bottom, label=lab)
        bottom += n
    ax.set_xticks(range(len(keys)), keys, rotation=45, ha="right", fontsize=7)
    ax.set(ylabel="seeds", title=title)
    ax.legend(fontsize=7)


def write(out_dir, name, res, fig=None):
    """Write name.json (and name.png from fig) atomically into out_dir; print the JSON."""
    from taichi_so.plots import save_figure

    os.makedirs(out_dir, exist_ok=True)
    res = dict(res, thresholds=metrics.THRESHOLDS, setting=SETTING, taichi_so=ts.__version__)
    path = os.path.join(out_dir, name + ".json")
    with open(path + ".tmp", "w") as fh:
        json.dump(res, fh, indent=1, default=_jsonable)
    os.replace(path + ".tmp", path)
    if fig is not None:
        save_figure(fig, os.path.join(out_dir, name + ".png"))
    print(json.dumps(res, indent=1, default=_jsonable))
    return res


def _jsonable(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(type(o))
