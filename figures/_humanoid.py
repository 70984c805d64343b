"""Shared by the HUMANOID learning figures (fig8, fig9, fig10): the learning rules as conditions,
the paper's least biased start, one batch per rule, and the measures of an emerging whole-body
pattern.

Rules and conditions. Every learning rule the project has is its own batch (RULES). Each rule
runs from the least biased start C = 0, h = 0 (c_init = h_init = 0) at the paper's rate 0.001 of
its rate parameter (eps; DEP: urate) and at the rule's own default rate, where that differs.
Protocol (as the TWOWHEELED figures, _twowheeled.protocol_setting): paper = sensor noise 0.1 for
the first 5 s, then a deterministic run; noisy = noise throughout; the atlas's named protocols
(kick60, ..., noise0.05: _twowheeled.PROTOCOLS) where the atlas confirmed a claim.

Measures per env (thresholds fixed here before any run was judged):
  amplitude(t)  the largest sensor std over the ROLL_S seconds up to t (recorded every
                COARSE_DT s)
  onset         the first time after which amplitude(t) stays above ONSET to the end of the run
                (none: no pattern emerged)
  window        the last WINDOW_S, every control step: _modes.periodicity (acf, period)
  periodic      acf > PERIODIC and amplitude > ONSET in the window
  active        the sensors whose std in the window is at least ACTIVE_FRACTION of the largest
  phase lock    the median over the active sensors of |cos(phase)| relative to the most active
                one at the period (1: every joint in phase or in anti-phase)
  frequency lock  the fraction of active sensors whose own autocorrelation period lies within
                FREQ_TOL of the env's period
  together      phase lock > LOCK and frequency lock > LOCK ("all angles with the same velocity")
  mirror defect |x - M x| / |x| over the window, M the body's left-right sensor mirror map
                (0: the motion is its own mirror image); symmetric when below MIRROR
"""
from __future__ import annotations

import os
import time

import numpy as np

import taichi_so as ts
from taichi_so.figures import _cli, _modes
from taichi_so.figures import _twowheeled as tw

RULES = {"ulr": "eps", "homeokinesis": "eps", "pimax": "eps", "dep": "urate"}   # rule -> rate parameter
PAPER_RATE = 0.001
START = dict(c_init=0.0, h_init=0.0)
SEEDS, SECONDS = 16, 600.0
SMOKE = dict(seeds=2, seconds=60.0)
COARSE_DT, ROLL_S, WINDOW_S = 0.1, 10.0, 30.0
ONSET, PERIODIC, ACTIVE_FRACTION, FREQ_TOL, LOCK, MIRROR = 0.1, 0.8, 0.3, 0.1, 0.8, 0.2
THRESHOLDS = dict(onset=ONSET, periodic=PERIODIC, active_fraction=ACTIVE_FRACTION, freq_tol=FREQ_TOL, lock=LOCK,
                  mirror=MIRROR, roll_s=ROLL_S, window_s=WINDOW_S)


def parser(doc, seconds=SECONDS):
    """The HUMANOID/HEXAPOD learning figures' command line: --smoke, --out, --seeds, --seconds,
    --seed, --controller (a rule or all), --protocol."""
    ap = _cli.parser(doc, smoke="short runs, 2 seeds, one rule (ulr), for the tests")
    _cli.add_sizes(ap, SEEDS, seconds)
    ap.add_argument("--controller", choices=tuple(RULES) + ("all",), default=None,
                    help="one learning rule, or all (default; --smoke: ulr)")
    ap.add_argument("--protocol", choices=tw.PROTOCOLS, default="paper")
    return ap


def sizes(args, full=(SEEDS, SECONDS), smoke=(SMOKE["seeds"], SMOKE["seconds"]), min_seconds=WINDOW_S + ROLL_S):
    """(seeds, seconds, rules) from the command line."""
    seeds, seconds = _cli.sizes(args, full, smoke, min_seconds)
    rules = [args.controller or ("ulr" if args.smoke else "all")]
    rules = [r for r in RULES if r in ts.controller_names()] if rules == ["all"] else rules
    return seeds, seconds, rules


def conditions(rule):
    """[(key, params)]: the paper's rate and the rule's default rate (when it differs)."""
    from taichi_so import controllers

    rate = RULES[rule]
    default = controllers.make(rule).PARAMS[rate].default
    out = [(f"{rate}={PAPER_RATE:g}", {rate: PAPER_RATE})]
    if default != PAPER_RATE:
        out.append((f"{rate}={default:g} (default)", {rate: default}))
    return out


def rule_batch(body, rule, conds, seeds, seed, params):
    """A Simulation of len(conds) x seeds envs: env c*seeds + s runs condition c ((key, params)
    over `params`) with noise seed s."""
    params = dict(params)
    for k in {k for _, c in conds for k in c}:
        params[k] = np.repeat([c[k] for _, c in conds], seeds)
    return ts.Simulation(body, envs=len(conds) * seeds, seed=np.tile(ts.env_seeds(seed, seeds), len(conds)),
                         controller=rule, params=params)


def run_rule(body, rule, seeds, seconds, seed, protocol, extra=None):
    """One batch of the rule's conditions x seeds from START; returns (sim, keys, coarse, fine):
    coarse records sensors and base every COARSE_DT up to the window, fine every control step in it."""
    conds = conditions(rule)
    sim = rule_batch(body, rule, conds, seeds, seed, dict(START, **tw.protocol_setting(protocol), **(extra or {})))
    t0 = time.time()
    total = int(round(seconds / sim.dt))
    window = int(round(WINDOW_S / sim.dt))
    every = max(1, int(round(COARSE_DT / sim.dt)))
    lead = (total - window) - (total - window) % every
    coarse = sim.run(steps=lead, record=("sensors", "base"), record_every=every)
    fine = sim.run(steps=total - lead, record=("sensors", "base"))
    print(f"# {body} {rule}: {sim.envs} envs x {seconds:g} s simulated in {time.time() - t0:.0f} s wall", flush=True)
    return sim, [k for k, _ in conds], coarse, fine


def rolling_amplitude(x, samples):
    """(time, env): the largest sensor std over the last `samples` records up to each record."""
    c1 = np.cumsum(np.concatenate([np.zeros((1,) + x.shape[1:]), x]), axis=0)
    c2 = np.cumsum(np.concatenate([np.zeros((1,) + x.shape[1:]), x * x]), axis=0)
    n = samples
    mean = (c1[n:] - c1[:-n]) / n
    var = np.maximum((c2[n:] - c2[:-n]) / n - mean * mean, 0.0)
    return np.sqrt(var).max(axis=-1)


def onset_time(amp, t):
    """The first time after which amp stays above ONSET to the end (nan: none), per env."""
    above = amp > ONSET
    out = np.full(amp.shape[1], np.nan)
    for e in range(amp.shape[1]):
        if above[-1, e]:
            below = np.nonzero(~above[:, e])[0]
            out[e] = t[below[-1] + 1] if len(below) else t[0]
    return out


def mirror_defect(x, partner, sign):
    """|x - M x| / |x| per env over the window; M x puts sign_i x_partner(i) at sensor i."""
    mx = x[:, :, partner] * sign[None, None, :]
    return np.sqrt(((x - mx) ** 2).sum((0, 2)) / np.maximum((x ** 2).sum((0, 2)), 1e-300))


def pattern_measures(sim, coarse, fine, sensors=None):
    """Per env, the module docstring's measures; sensors: the names of those to judge (default
    all; the mirror defect is always over all)."""
    names = sim.sensor_names
    missing = [n for n in (sensors or ()) if n not in names]
    if missing:
        raise SystemExit(f"taichi-so figure: the body has no sensor '{missing[0]}'")
    sel = np.arange(sim.model.ns) if sensors is None else np.array([names.index(n) for n in sensors])
    xc, xf = coarse["x"][..., sel], fine["x"][..., sel]
    roll = int(round(ROLL_S / COARSE_DT))
    amp_t = rolling_amplitude(xc, roll)
    t_amp = coarse["time"][roll - 1:]
    onset = onset_time(amp_t, t_amp)
    dt = sim.dt
    amp, acf, period = _modes.periodicity(xf, dt)
    E = xf.shape[1]
    lock, freq = np.zeros(E), np.zeros(E)
    for e in range(E):
        std = xf[:, e].std(0)
        active = np.nonzero(std >= ACTIVE_FRACTION * std.max())[0]
        ref = int(np.argmax(std))
        ph = [_modes.phase(xf[:, e:e + 1, ref], xf[:, e:e + 1, i], period[e:e + 1], dt)[0] for i in active]
        lock[e] = np.median(np.abs(np.cos(np.radians(ph))))
        own = np.array([_modes._acf_peak(xf[:, e, i])[1] * dt for i in active])
        freq[e] = np.mean(np.abs(own - period[e]) <= FREQ_TOL * max(period[e], dt))
    mm = sim.model.mirrors.get("y")
    defect = np.full(E, np.nan)
    if mm is not None:
        defect = mirror_defect(fine["x"], np.asarray(mm.sensor_partner), np.asarray(mm.sensor_sign, dtype=float))
    periodic = (acf > PERIODIC) & (amp > ONSET)
    return dict(onset=onset, amplitude=amp, acf=acf, period=period, phase_lock=lock, frequency_lock=freq,
                periodic=periodic, emerged=np.isfinite(onset) & periodic, together=(lock > LOCK) & (freq > LOCK),
                mirror_defect=defect, symmetric=defect < MIRROR, amplitude_t=amp_t[::10], amplitude_time=t_amp[::10])


TRACE = "amplitude_t"     # the keys of pattern_measures that are time series, not per-env numbers


def summarise(m, rows):
    """Per condition: counts of the boolean measures and medians of the numbers."""
    out = {}
    for key, s in rows.items():
        env = {k: v for k, v in m.items() if not k.startswith(TRACE)}
        d = {k: int(v[s].sum()) for k, v in env.items() if v.dtype == bool}
        d.update({f"median_{k}": float(np.nanmedian(v[s])) if np.isfinite(v[s]).any() else None
                  for k, v in env.items() if v.dtype != bool})
        d["of"] = s.stop - s.start
        out[key] = d
    return out


def claim(ok, text):
    """The claim's count and verdict, and envs: the seeds (indices within the condition) where it holds."""
    n = int(np.sum(ok))
    return dict(claim=text, holds=n, of=int(np.size(ok)), verdict=_modes.verdict(n, np.size(ok)),
                envs=np.nonzero(np.atleast_1d(ok))[0].tolist())


def per_env(m):
    return {k: v.tolist() for k, v in m.items() if not k.startswith(TRACE)}


def figure(name, doc, body, claims, judge, argv=None, sensors=None, extra=None, runner=None, measure=None):
    """The driver of a HUMANOID learning figure: for each rule one batch (run_rule), its
    measures (pattern_measures over `sensors`, default all), then judge(m, sim, coarse, fine, s)
    -> {claim: bool per env of the condition rows s} for every key of `claims` ({key: text}).
    runner and measure replace run_rule and pattern_measures (same arguments: the HEXAPOD's).
    Writes NAME[_PROTOCOL][_RULE].json and .png (a single rule names its file) into --out."""
    args = parser(doc).parse_args(argv)
    seeds, seconds, rules = sizes(args)
    by_rule, found, envs, traces, diverged = {}, {}, {}, {}, {}
    for rule in rules:
        sim, keys, coarse, fine = (runner or run_rule)(body, rule, seeds, seconds, args.seed, args.protocol, extra)
        m = (measure or pattern_measures)(sim, coarse, fine, sensors)
        rows = {k: slice(i * seeds, (i + 1) * seeds) for i, k in enumerate(keys)}
        for k, s in rows.items():
            ok = judge(m, sim, coarse, fine, s)        # may add per-env numbers of its own to m
            for c, text in claims.items():
                found[f"{rule} {k}: {c}"] = claim(ok[c], text)
        by_rule[rule] = summarise(m, rows)
        envs[rule] = per_env(m)
        traces[rule] = (m["amplitude_time"], m["amplitude_t"], fine["x"][:, 0], sim.sensor_names, sim.dt, keys, seeds)
        diverged[rule] = dict(sim.diverged)
    result = dict(figure=name, body=body, seeds=seeds, seconds=seconds, protocol=args.protocol,
                  noise=tw.protocol_setting(args.protocol), start=START, paper_rate=PAPER_RATE, thresholds=THRESHOLDS,
                  by_rule=by_rule, claims=found, per_env=envs, diverged=diverged, taichi_so=ts.__version__)
    out_stem = stem(name, args, rules)
    result["files"] = {ext: os.path.join(args.out, out_stem + "." + ext) for ext in ("json", "png")}
    return _cli.finish(args.out, out_stem, result, plot(traces, name))


def stem(name, args, rules):
    """NAME[_PROTOCOL][_RULE]: a run of a single rule names its file."""
    return name + tw.protocol_suffix(args.protocol) + ("" if len(rules) > 1 else f"_{rules[0]}")


def plot(traces, name):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, len(traces), figsize=(6 * len(traces), 8), squeeze=False)
    for j, (rule, (t, amp, x0, names, dt, keys, seeds)) in enumerate(traces.items()):
        for i, k in enumerate(keys):
            ax[0, j].plot(t, amp[:, i * seeds:(i + 1) * seeds], color=f"C{i}", lw=0.6, alpha=0.7)
            ax[0, j].plot([], [], color=f"C{i}", label=k)
        ax[0, j].axhline(ONSET, color="grey", lw=0.5)
        ax[0, j].set(title=f"{rule}: rolling amplitude, every env", xlabel="t [s]", ylabel="largest sensor std")
        ax[0, j].legend(fontsize=8)
        show = min(len(x0), int(round(10.0 / dt)))
        tt = np.arange(show) * dt
        for i in np.argsort(-x0.std(0))[:6]:
            ax[1, j].plot(tt, x0[:show, i], label=names[i], lw=0.8)
        ax[1, j].set(title=f"{rule} {keys[0]}, env 0: the last window", xlabel="t [s] (window)")
        ax[1, j].legend(fontsize=7, ncol=2)
    fig.suptitle(name)
    return fig
