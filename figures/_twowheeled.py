"""What the TWOWHEELED figure scripts (Figs. 4-7, the wheel-size sweep, so2_sensitivity) share:
the paper's setting per learning rule and noise protocol (Config), one batched run of several
conditions x seeds, the pattern and liveness measurements of each env, trajectory panels and
the JSON output.

Every script takes --controller {ulr, pimax, dep} (default ulr) and --protocol (PROTOCOLS,
default paper); conditions are written in the paper's terms and Config.params translates them
to the chosen rule. The setting (Config.setting) is the paper's where it says something and the
rule's own defaults (LPZRobots' where they come from there) where it does not:
  protocol     'paper' (default): sensor noise 0.1, white uniform, for the first NOISE_SECONDS
               = 5 s of simulated time, then none, so the rest of the run is a pure function of
               (parameters, seed): the paper's "behaviour code" (Sect. 6.1, a little noise for a
               short time interval, then deterministic). 'noisy': noise 0.1 for the whole run.
               The behaviour atlas's conditions where a claim was confirmed away from the paper's
               protocol (docs/atlas.md), by the atlas's names (taichi_so.atlas.PERTURBATIONS):
               'kick60', 'kick600' (the kick of 0.1 for 60 or 600 s, then none) and 'noise0.003',
               'noise0.01', 'noise0.05' (the paper's kick, then a permanent white noise of that
               strength: noise_after).
               Every condition that sets noise or noise_tau (so2_sensitivity's noise factors,
               the fixed SO(2) comparison of Fig. 4, the ideal plant) keeps the protocol's
               noise interval (noise_seconds).
  controller   RULES: per rule its setting, its two READINGS and its RATE parameter.
               ulr    ULR (Eqs. 7-11), delta x = the change of the sensor values in one control
                      step (the paper's footnote 2), beta = 1.5 (the paper: beta > 1), forward
                      model learned with eps_A = 0.1, A = I, S = 0 at the start, no update
                      clipping or damping. The paper leaves open what delta x_{t+1} of Eq. 10 is;
                      each figure runs both readings: 'measured', the next measured sensor change
                      (delta_x = 0), and 'propagated', delta x carried one step forward through
                      the model, L delta x + xi (delta_x = 2, as in LPZRobots' PiMax;
                      docs/learning.md)
               pimax  LPZRobots' PiMax (tau = 2) with eps, c_init and beta = 1.5 as the paper's
                      ULR, everything else the rule's defaults; readings 'xi-based' (delta_x = 3,
                      PiMax's own) and 'footnote2' (delta_x = 2: delta x measured, delta x_{t+1}
                      propagated through the model)
               dep    DEP (Der & Martius 2015) with its defaults (C = 0 at the start); the rate of
                      its C dynamics, urate, takes the place of eps; readings 'plain' (chi_norm
                      = 0) and 'normalised' (chi_norm = 1)
  eps          0.001 (Figs. 4 right, 5, 6, 7); Fig. 4 left uses eps > 0.01. A condition's eps
               sets the rule's RATE parameter (eps for ulr and pimax, urate for dep)
  c_init       1.0 ("C = c I with c close to 1", footnote 6; ulr and pimax); Fig. 7 uses its
               caption's 1.2 (all rules)
  timing       dt = 0.01 s control period (LPZRobots simstepsize 0.01, controlinterval 1),
               64 physics substeps (0.156 ms): the step at which docs/twowheeled.md's numbers
               were made. The body's own default is now 10 ms (implicit contact; the spurious
               wheel state that forced 0.156 ms was the motor cap, bodies/twowheeled.py "Step
               size"); the figures keep 0.156 ms until they are re-run at it
A parameter a condition sets that the chosen rule does not have is dropped with a printed note.
Each condition runs SEEDS envs that differ only in their noise seed; env s of every
condition uses the same seed, so conditions start from the same noise ("the same start").
Nothing here is tuned to a figure: the thresholds of the labels are metrics.THRESHOLDS, those
of the liveness test ALIVE (both fixed before any run was judged).
"""
from __future__ import annotations

import time

import numpy as np

import taichi_so as ts
from taichi_so.figures import _cli
from taichi_so import metrics

CONTROLLERS = ("ulr", "pimax", "dep")
PROTOCOLS = ("paper", "noisy", "kick60", "kick600", "noise0.003", "noise0.01", "noise0.05")
NOISE = 0.1               # sensor noise strength (LPZRobots' default), white uniform
NOISE_SECONDS = 5.0       # the paper protocol: noise only during the first 5 s of simulated time
PHYSICS_STEP = 0.01 / 64   # s: the step of the published figure numbers (not the body's default 10 ms)
RUN_SETTING = dict(dt=0.01, substeps=64)
RULES = {
    "ulr": dict(rate="eps", setting=dict(eps=0.001, c_init=1.0, beta=1.5, eps_A=0.1, delta_x=0),
                readings={"measured": dict(delta_x=0), "propagated": dict(delta_x=2)}),
    "pimax": dict(rate="eps", setting=dict(eps=0.001, c_init=1.0, beta=1.5),
                  readings={"xi-based": dict(delta_x=3), "footnote2": dict(delta_x=2)}),
    "dep": dict(rate="urate", setting=dict(),
                readings={"plain": dict(chi_norm=0), "normalised": dict(chi_norm=1)}),
}
SEEDS = 16
SECONDS = 3600.0
LATE = 1.0 / 3.0          # the analysis window: the last third of the run
RECORD_DT = 0.2           # s between records in the analysis window (1 s before it)
SMOKE = dict(seeds=2, seconds=30.0)

# Learning alive in the analysis window. Fixed before any run was judged: an env is alive if C
# still moves (C_motion, the mean of ||C(t) - C(t - 10 s)||_F, above 1e-3) or the wheel sensors
# still vary (sensor_std, the std over the window of each wheel sensor, mean of the two, above
# 1e-3; a fixed point of the loop has ~0 once the noise has stopped). Note: under the noisy
# protocol the sensors carry the noise itself, so sensor_std is then >= ~0.058 for every env.
ALIVE = dict(C_motion=1e-3, sensor_std=1e-3, lag_s=10.0)
# The window's records are RECORD_DT = 20 control steps apart, so a loop that flips its sign
# every control step (DEP on the TWOWHEELED does) looks constant in them. sensor_std_tail is
# the same std over TAIL_S of full-rate records after the run; alive counts either. (Added after
# a probe run showed that aliasing; the thresholds were not changed.)
TAIL_S = 2.0


def protocol_setting(protocol):
    """The noise parameters of a protocol (PROTOCOLS): the atlas's named ones from its table."""
    if protocol not in PROTOCOLS:
        raise SystemExit(f"taichi-so figure: unknown protocol '{protocol}'; allowed: {', '.join(PROTOCOLS)}")
    if protocol in ("paper", "noisy"):
        return dict(noise=NOISE, noise_tau=1.0, noise_seconds=NOISE_SECONDS if protocol == "paper" else np.inf)
    from taichi_so.atlas import PERTURBATIONS

    return dict(PERTURBATIONS[protocol], noise_tau=1.0)


def protocol_suffix(protocol):
    """'' (paper), '_noisy', or '_' + an atlas protocol's name: what output names carry."""
    return "" if protocol == "paper" else "_" + protocol


class Config:
    """The chosen rule and noise protocol: setting, readings, rate parameter, output names."""

    def __init__(self, controller="ulr", protocol="paper"):
        if controller not in RULES:
            raise SystemExit(f"taichi-so figure: unknown controller '{controller}'; allowed: {', '.join(RULES)}")
        self.controller, self.protocol = controller, protocol
        rule = RULES[controller]
        self.rate = rule["rate"]
        self.readings = dict(rule["readings"])
        self.setting = dict(rule["setting"], **RUN_SETTING, **protocol_setting(protocol))
        self.suffix = f"_{controller}" + protocol_suffix(protocol)
        self._noted = set()

    @property
    def reading_names(self):
        return list(self.readings)

    def rate_key(self, value):
        """'eps=0.001' (ulr, pimax) or 'urate=0.001' (dep): the label of a rate condition."""
        return f"{self.rate}={value:g}"

    @property
    def noise_interval(self):
        s, after = self.setting["noise_seconds"], self.setting.get("noise_after", 0.0)
        return ("the whole run" if np.isinf(s) else f"the first {s:g} s, then " +
                (f"{after:g} for the rest of the run" if after else "none"))

    @property
    def title(self):
        return f"{self.controller.upper()}, {self.protocol} protocol (noise {NOISE:g} for {self.noise_interval})"

    def describe(self):
        """What goes into every JSON: controller, protocol and the setting."""
        return dict(controller=self.controller, protocol=dict(name=self.protocol, noise=NOISE,
                    noise_seconds=self.setting["noise_seconds"], noise_after=self.setting.get("noise_after", 0.0),
                    noise_interval=self.noise_interval),
                    rate_parameter=self.rate, readings=self.readings, setting=self.setting)

    def note(self, msg):
        if msg not in self._noted:
            self._noted.add(msg)
            print(f"note: {msg}", flush=True)

    def params(self, cond, controller=None, body="twowheeled", where=""):
        """The condition cond (paper terms, over the setting) as parameters of `controller`
        (default: the chosen rule): eps -> the rule's rate parameter, parameters the
        controller lacks dropped (with a note when the condition set them)."""
        controller = controller or self.controller
        tables = _tables(controller, body)
        own = controller == self.controller
        merged = {}
        for src, items in (("setting", self.setting), ("condition", cond)):
            for k, v in items.items():
                if own and k == "eps" and self.rate != "eps":
                    k = self.rate
                if not any(k in t for t in tables):
                    if src == "condition" or own:
                        self.note(f"controller '{controller}' has no parameter '{k}': dropped"
                                  + (f" from '{where}'" if where else ""))
                    continue
                merged[k] = v
        return merged


def config(args):
    return Config(args.controller, args.protocol)


# The default configuration (ULR, paper protocol), for readers of the module.
SETTING = Config().setting
READINGS = RULES["ulr"]["readings"]


def setup(doc, argv):
    """The TWOWHEELED figures' prologue: (args, seeds, seconds, cfg) from the command line."""
    ap = _cli.parser(doc, smoke="a few seconds and 2 seeds, for the tests")
    add_args(ap)
    args = ap.parse_args(argv)
    seeds, seconds = sizes(args)
    return args, seeds, seconds, config(args)


def add_args(ap):
    """--seeds, --seconds, --seed, --controller, --protocol (the parser has --smoke and --out)."""
    _cli.add_sizes(ap, SEEDS, SECONDS)
    ap.add_argument("--controller", choices=CONTROLLERS, default="ulr",
                    help="learning rule (default ulr); its readings, rate parameter and setting: _twowheeled.RULES")
    ap.add_argument("--protocol", choices=PROTOCOLS, default="paper",
                    help=f"paper (default): sensor noise {NOISE:g} for the first {NOISE_SECONDS:g} s, then a "
                         f"deterministic run; noisy: noise {NOISE:g} for the whole run; the atlas's kick60, kick600 "
                         f"(a longer kick) and noise0.003, noise0.01, noise0.05 (the kick, then that noise for good)")


def sizes(args):
    return _cli.sizes(args, (SEEDS, SECONDS), (SMOKE["seeds"], SMOKE["seconds"]))


def batch(conditions, seeds, cfg, seed=1, controller=None, body="twowheeled", keys=None):
    """A Simulation of len(conditions) x seeds envs; env c*seeds + s runs condition c with
    noise seed s. Each condition is a dict of parameters in the paper's terms over cfg's
    setting (Config.params); controller defaults to cfg's rule."""
    controller = controller or cfg.controller
    if controller not in ts.controller_names():
        raise SystemExit(f"taichi-so figure: controller '{controller}' is not available in this taichi_so "
                         f"(it has {', '.join(ts.controller_names())})")
    keys = keys or [c.get("key", "") for c in conditions]
    conds = [cfg.params({k: v for k, v in c.items() if k != "key"}, controller, body, where)
             for c, where in zip(conditions, keys)]
    names = sorted({k for c in conds for k in c})
    params = {}
    for k in names:
        vals = [c[k] if k in c else _default(k, controller, body) for c in conds]
        params[k] = np.repeat(np.asarray(vals, dtype=float), seeds)
    for k in ("dt", "substeps"):
        if k in params:
            params[k] = params[k][0]
    env_seed = np.tile(ts.env_seeds(seed, seeds), len(conditions))
    return ts.Simulation(body, envs=len(conditions) * seeds, seed=env_seed, controller=controller, params=params)


def _tables(controller, body="twowheeled"):
    from taichi_so import bodies, controllers
    from taichi_so.params import RUN_PARAMS

    return (bodies.get(body).PARAMS, RUN_PARAMS, controllers.make(controller).PARAMS)


def _default(name, controller, body="twowheeled"):
    for table in _tables(controller, body):
        if name in table:
            return table[name].default
    raise ValueError(f"unknown parameter '{name}'")


def param_range(name, controller):
    """(lo, hi) of a controller parameter, or None if the controller lacks it."""
    from taichi_so import controllers

    p = controllers.make(controller).PARAMS.get(name)
    return None if p is None else (p.lo, p.hi)


def run(sim, seconds, late=LATE, record_dt=RECORD_DT, coarse_dt=1.0, tail_s=None):
    """Run `seconds`, recording every coarse_dt before the analysis window and every record_dt in
    it, then tail_s (default TAIL_S) more at the full control rate, sensors only (out['x_tail']);
    returns (out, window_start_index). Recording does not change the trajectory."""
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
    tail = int(round((TAIL_S if tail_s is None else tail_s) / sim.dt))
    if tail > 0:
        out["x_tail"] = sim.run(steps=tail, record=("sensors",), record_every=1)["x"]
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


def liveness(out, start):
    """Per env, over the window out[start:]: is learning still alive?
      C_motion    mean over the window's times t of ||C(t) - C(t - 10 s)||_F, over the t that have
                  a record exactly 10 s before (records are 1 s apart before the window and
                  RECORD_DT in it); where none has, C(t - 10 s) is the latest record at or before
                  it; NaN if no window time lies 10 s after the first record
      h_motion    the same for h
      C_drift     ||C(end) - C(window start)||_F
      sensor_std  the std over the window of each sensor channel (the two wheel sensors of the
                  TWOWHEELED), mean over the channels
      sensor_std_tail  the same over out['x_tail'] (full rate, after the run; see TAIL_S)
      alive       C_motion > ALIVE['C_motion'] or sensor_std > ALIVE['sensor_std']
    Any C shape works (the rule's C of any controller; fixed controllers give C_motion = 0)."""
    t = np.asarray(out["time"], dtype=float)
    res = {}
    E = out["base_pos"].shape[1] if "base_pos" in out else (out["C"].shape[1] if "C" in out else out["x"].shape[1])
    if "x" in out:
        res["sensor_std"] = out["x"][start:].std(axis=0).reshape(E, -1).mean(axis=-1)
    if "x_tail" in out:
        res["sensor_std_tail"] = out["x_tail"].std(axis=0).reshape(E, -1).mean(axis=-1)
    lag = ALIVE["lag_s"]
    tw_ = t[start:]
    j = np.searchsorted(t, tw_ - lag + 1e-6, side="right") - 1     # the latest record at or before t - lag
    ok = j >= 0
    exact = ok & (np.abs(t[np.maximum(j, 0)] - (tw_ - lag)) < 1e-6)
    if exact.any():
        ok = exact
    i = np.arange(start, len(t))
    for name in ("C", "h"):
        if name not in out:
            continue
        v = np.asarray(out[name]).reshape(len(t), E, -1)
        if ok.any():
            res[f"{name}_motion"] = np.linalg.norm(v[i[ok]] - v[j[ok]], axis=-1).mean(axis=0)
        else:
            res[f"{name}_motion"] = np.full(E, np.nan)
        if name == "C":
            res["C_drift"] = np.linalg.norm(v[-1] - v[start], axis=-1)
    moving = res["C_motion"] > ALIVE["C_motion"] if "C_motion" in res else np.zeros(E, dtype=bool)
    varying = res["sensor_std"] > ALIVE["sensor_std"] if "sensor_std" in res else np.zeros(E, dtype=bool)
    if "sensor_std_tail" in res:
        varying = varying | (res["sensor_std_tail"] > ALIVE["sensor_std"])
    res["alive"] = moving | varying
    return res


def liveness_parts(res):
    """The two halves of the alive test per env: C still moves (C_motion above ALIVE) and the
    sensors still vary (sensor_std or sensor_std_tail above ALIVE). A loop that chatters with a
    frozen C is alive by the second only."""
    E = len(res["alive"])
    cm = np.asarray(res.get("C_motion", np.zeros(E)), dtype=float)
    xs = np.maximum(np.asarray(res.get("sensor_std", np.zeros(E)), dtype=float),
                    np.asarray(res.get("sensor_std_tail", np.zeros(E)), dtype=float))
    return np.nan_to_num(cm) > ALIVE["C_motion"], xs > ALIVE["sensor_std"]


def measure(out, start):
    """Per-env numbers and labels of the window out[start:] (see metrics.classify), C's
    structure (controller_structure, for 2 x 2 C), the periodicity of h and of the sensors,
    and the liveness of learning (liveness)."""
    w = slice(start, None)
    t = out["time"][w]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    labels, m = metrics.classify(out["base_pos"][w, :, :2], metrics.motion(out["base_vel"][w], out["base_angvel"][w]), dt)
    res = dict(label=labels, **{k: np.asarray(v) for k, v in m.items()})
    lags = (int(1.0 / dt), min(int(60 / dt), len(t) // 2 - 2))
    if "C" in out and out["C"].shape[-2:] == (2, 2):
        C = out["C"][w]
        res.update(controller_structure(C))
        res["C_mean"] = C.mean(axis=0)
    if "h" in out:
        res["h_mean"] = out["h"][w].mean(axis=0)
        res["h_periodicity"] = metrics.periodicity(metrics.smooth(out["h"][w], round(1.0 / dt)), *lags)[0]
    if "x" in out:
        x = metrics.smooth(out["x"][w], round(1.0 / dt))
        res["sensor_periodicity"] = metrics.periodicity(x, *lags)[0]
    res.update(liveness(out, start))
    return res


SO2_INDEX_MAX, ALPHA_MIN, RHO_MIN = 0.1, 0.05, 0.5


def so2_test(res):
    """Fig. 5's claim per env: C nearly a scaled rotation rho R(alpha) (so2_index < SO2_INDEX_MAX)
    that really rotates (|alpha| > ALPHA_MIN rad; c I has alpha = 0) and acts (rho > RHO_MIN)."""
    return (res["so2_index"] < SO2_INDEX_MAX) & (np.abs(res["rotation_angle"]) > ALPHA_MIN) & (res["rho"] > RHO_MIN)


LIVENESS_KEYS = ("C_motion", "h_motion", "C_drift", "sensor_std", "sensor_std_tail")
MEDIAN_KEYS = ("speed", "turn_rate", "periodicity", "period", "recurrence", "elongation", "extent",
               "sensor_periodicity", "h_periodicity") + LIVENESS_KEYS


def condition_summary(res, envs, seeds=None):
    """Label counts, median numbers (pattern, C's structure, liveness) and how many envs are
    alive (holds/of) of the envs envs (a slice or index list)."""
    idx = np.arange(len(res["alive"]))[envs]
    out = dict(seeds=int(len(idx)))
    if "label" in res:
        labels = [res["label"][i] for i in idx]
        out["labels"] = {lab: labels.count(lab) for lab in metrics.LABELS if lab in labels}
    else:
        out["labels"] = {}
    med = {}
    for k in MEDIAN_KEYS:
        if k in res:
            med[k] = float(np.nanmedian(np.asarray(res[k], dtype=float)[idx]))
    if "so2_index" in res:
        med.update(structure_medians(res, idx))
    out["median"] = med
    out["alive"] = count(res["alive"], idx)
    out["C_moving"], out["sensors_varying"] = (count(v, idx) for v in liveness_parts(res))
    if "C_mean" in res:
        out["C_mean_env0"] = np.round(res["C_mean"][idx[0]], 4).tolist()
    if "h_mean" in res:
        out["h_mean_env0"] = np.round(res["h_mean"][idx[0]], 4).tolist()
    return out


def per_env(res, idx):
    keys = [k for k in ("speed", "turn_rate", "periodicity", "period", "recurrence", "elongation", "extent",
                        "so2_index", "rotation_angle", "rho", "h_periodicity") + LIVENESS_KEYS if k in res]
    return [dict(env=int(i), label=res["label"][i], alive=bool(res["alive"][i]),
                 **{k: _sig(res[k][i]) if k in LIVENESS_KEYS else round(float(res[k][i]), 4) for k in keys})
            for i in idx]


def _sig(v, digits=4):
    """v rounded to `digits` significant digits (small liveness numbers keep their size)."""
    return float(f"{float(v):.{digits}g}")


def count(ok, idx):
    """holds / of / fraction of the boolean per-env array ok over the envs idx."""
    ok = np.asarray(ok, dtype=bool)[np.arange(len(ok))[idx]]
    return dict(holds=int(ok.sum()), of=int(len(ok)), fraction=round(float(ok.mean()) if len(ok) else 0.0, 3))


def fraction(res, idx, labels):
    idx = list(np.arange(len(res["label"]))[idx])
    hit = sum(res["label"][i] in labels for i in idx)
    return dict(holds=int(hit), of=len(idx), fraction=round(hit / max(len(idx), 1), 3))


ALIVE_CLAIM = "learning alive in the last third"


def alive_claims(res, rows):
    """The claim 'learning alive in the last third' per condition (rows: key -> envs)."""
    out = {}
    for key, envs in rows.items():
        f = count(res["alive"], envs)
        out[f"{ALIVE_CLAIM}: {key}"] = dict(f, claim=ALIVE_CLAIM, verdict=alive_verdict(f))
    return out


def alive_verdict(frac):
    return f"alive in {frac['holds']} of {frac['of']} seeds"


def print_liveness(conditions):
    """One line per condition: alive count and the medians of the liveness and structure numbers."""
    print(f"# learning alive in the last third: C_motion > {ALIVE['C_motion']:g} or sensor_std > "
          f"{ALIVE['sensor_std']:g} (medians over the seeds)")
    print(f"{'condition':>36s} {'alive':>6s} {'C_motion':>9s} {'h_motion':>9s} {'C_drift':>9s} {'sens_std':>9s} "
          f"{'h_per':>6s} {'so2_idx':>7s} {'alpha':>7s}")
    for k, c in conditions.items():
        m, a = c["median"], c.get("alive")
        if a is None:
            continue
        g = lambda name: m.get(name, float("nan"))  # noqa: E731
        print(f"{k:>36s} {a['holds']:>3d}/{a['of']:<2d} {g('C_motion'):9.2e} {g('h_motion'):9.2e} {g('C_drift'):9.2e} "
              f"{g('sensor_std'):9.2e} {g('h_periodicity'):6.2f} {g('so2_index'):7.3f} {g('rotation_angle'):7.3f}")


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


def write(out_dir, name, res, cfg, fig=None):
    """Write name + cfg.suffix + .json (and .png from fig, titled with the controller and the
    protocol) atomically into out_dir; print the JSON. Returns res as written."""
    res = dict(res, **cfg.describe(), alive_thresholds=ALIVE, thresholds=metrics.THRESHOLDS,
               taichi_so=ts.__version__)
    if fig is not None:
        fig.suptitle(f"{name}: {cfg.title}", fontsize=12)
    return _cli.finish(out_dir, name + cfg.suffix, res, fig, print_json=True)
