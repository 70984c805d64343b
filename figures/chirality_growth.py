"""The measure of the symmetry breaking (issue 29): from a mirror-symmetric C = c_init I with a
tiny mirror-odd seed C_J = (C21 - C12) / 2 = 1e-4, does C_J grow or decay under each learning
rule and operating point, and at what rate lambda_J? On the ideal plant x' = y + noise (the
'autistic' map, a = 1, two channels) against the linearised theory (docs/atlas.md), and on
TWOWHEELED, where there is none.

Every condition runs SEEDS noise seeds twice, with the seed +1e-4 and with its mirror image
-1e-4 under the same noise. Measured per condition, in units of one control step (dt = 0.01 s;
x 100 for 1/s), with metrics.growth_rate (its fit window, the last two thirds, fixed there):
  lambda_J        growth rate of the response r = (C_J(+) - C_J(-)) / 2 to the seed, median over
                  the seeds: the part of C_J that the noise drives with its own sign cancels, and
                  so do the even orders of the seed
  lambda_raw      growth rate of |C_J| itself (sign-aligned with the seed, the noise-driven part
                  included), median over all 2 SEEDS envs
  chirality_late  median |C_J / ||C|| | of all envs over the last third (metrics.chirality_late)
  c_end           the ensemble mean of (C11 + C22) / 2 at the end (the mirror-even part drifts)
  theory          ideal plant only: the linearised C_J(k) integrated along the measured mean
                  mirror-even trajectory (c, e, h_e)(k), fitted like the measurement
                  (figures/_chirality_theory.py); the theory ends where the loop's linearised
                  gain reaches 0.9, and both are then fitted on the record up to there; 'n/a'
                  if that is less than half the run or the rule has none there. closed_form is
                  the rate at c_init itself
  agrees          |lambda_J - theory| <= TOL_REL |theory| + TOL_ABS U, U the rule's rate unit
                  per step: eps sigma2 (ulr, homeokinesis), eps (pimax), urate (dep)
Operating points (IDEAL, TWOWHEELED; fixed before any run): the rule and its reading, its rate,
the perturbation (permanent white sensor noise, or the paper's kick: noise 0.1 for the first 5 s,
then none) and c_init. Ideal-plant runs are sized by the theory (run_calls) so that the reference
point (noise 0.05, c_init 0.6) stays in the theory's domain.

    taichi-so figure chirality_growth [--smoke] [--seeds K] [--seconds S] [--seed N] [--out DIR]
                                      [--part ideal|twowheeled|both]
"""
from __future__ import annotations

import os
import time

import numpy as np

import taichi_so as ts
from taichi_so import metrics
from taichi_so.figures import _cli
from taichi_so.figures import _chirality_theory as th

NAME = "chirality_growth"
SEED_CJ = 1e-4           # the mirror-odd seed put into C (and DEP's C_upd)
DT = 0.01                # control period of both bodies [s]
SEEDS = 8
TW_SECONDS = 600.0
RECORDS = 200            # records per run (plus the seeded state at k = 0)
# Agreement with the theory, fixed before any run (docs/atlas.md, "Tolerance"): 15% of the
# predicted rate plus 5% of the rule's rate unit (for predicted rates near 0).
TOL_REL, TOL_ABS = 0.15, 0.05
PERTURBATIONS = {
    "noise 0.02": dict(noise=0.02, noise_seconds=np.inf),
    "noise 0.05": dict(noise=0.05, noise_seconds=np.inf),
    "kick": dict(noise=0.1, noise_seconds=5.0),           # the paper's protocol
}
TW_PERTURBATIONS = {
    "noise 0.01": dict(noise=0.01, noise_seconds=np.inf),
    "noise 0.05": dict(noise=0.05, noise_seconds=np.inf),
    "kick": dict(noise=0.1, noise_seconds=5.0),
}
REF = dict(c_init=0.6, noise=0.05)     # the point that sizes an ideal-plant run
N_MIN, N_MAX = 3000, 200_000
IDEAL_C = (0.3, 0.6, 1.2)              # 1.2: started at the loop's symmetric fixed point x = (x*, x*)
DEP_C = (-1.0,)                        # DEP's symmetric state is C = -g I (docs/atlas.md)
# (label, controller, parameters, rates, c_inits): the ideal plant. 'exact model': the forward
# model frozen at the plant's truth (A = I, S = 0, b = 0), the theory's assumption; otherwise the
# rule learns it with its default rate (eps_A 0.1), as it runs on a body.
EXACT = dict(learn_model=0)
IDEAL = [
    ("ulr measured", "ulr", dict(delta_x=0), (0.1, 0.01), IDEAL_C),
    ("ulr measured, exact model", "ulr", dict(delta_x=0, **EXACT), (0.1, 0.01), IDEAL_C),
    ("ulr xi", "ulr", dict(delta_x=1), (0.1,), IDEAL_C),
    ("ulr xi, exact model", "ulr", dict(delta_x=1, **EXACT), (0.1,), IDEAL_C),
    ("ulr propagated", "ulr", dict(delta_x=2), (0.1, 0.01), IDEAL_C),
    ("ulr propagated, exact model", "ulr", dict(delta_x=2, **EXACT), (0.1, 0.01), IDEAL_C),
    ("ulr xi-propagated", "ulr", dict(delta_x=3), (0.1,), IDEAL_C),
    ("ulr xi-propagated, exact model", "ulr", dict(delta_x=3, **EXACT), (0.1,), IDEAL_C),
    ("homeokinesis", "homeokinesis", dict(), (0.01, 0.001), IDEAL_C),
    ("homeokinesis, exact model", "homeokinesis", dict(EXACT), (0.01, 0.001), IDEAL_C),
    ("pimax, exact model", "pimax", dict(learn_model=0, s_init=0.0), (0.001, 0.0001), IDEAL_C),
    ("pimax default", "pimax", dict(), (0.001,), IDEAL_C),
    ("dep g=0.6", "dep", dict(synboost=2.0), (0.01,), DEP_C),
    ("dep default", "dep", dict(), (0.1,), DEP_C),
]
# TWOWHEELED at its default step (10 ms), each rule's setting of figures/_twowheeled.py.
TW_C = (1.0, 1.2)
TWOWHEELED = [
    ("ulr measured", "ulr", dict(delta_x=0, beta=1.5, eps_A=0.1), (0.01,), TW_C),
    ("ulr propagated", "ulr", dict(delta_x=2, beta=1.5, eps_A=0.1), (0.01,), TW_C),
    ("homeokinesis", "homeokinesis", dict(), (0.01,), TW_C),
    ("pimax", "pimax", dict(beta=1.5), (0.001,), TW_C),
    ("dep", "dep", dict(), (0.1,), TW_C),
]
SMOKE_IDEAL = [("ulr measured, exact model", "ulr", dict(delta_x=0, **EXACT), (0.1,), (0.6,))]
SMOKE_TW = [("ulr measured", "ulr", dict(delta_x=0, beta=1.5, eps_A=0.1), (0.01,), (1.0,))]
SMOKE_PERT = ("noise 0.05", "kick")


def rate_name(controller):
    return "urate" if controller == "dep" else "eps"


def sigma2(noise):
    """Variance of noise * U(-1, 1)."""
    return noise ** 2 / 3.0


def rate_unit(controller, rate, noise):
    """U: the natural size of lambda_J per step (ulr, homeokinesis: eps sigma2; pimax: eps; dep: urate)."""
    return rate * sigma2(noise) if controller in ("ulr", "homeokinesis") else rate


def run_calls(controller, p, rate):
    """Calls per ideal-plant run, from the theory alone: 1 / |lambda_J| at REF, shortened to 0.8 of
    the calls after which the mean-field even dynamics from REF reaches the theory's gain limit,
    within [N_MIN, N_MAX]; DEP and rules without theory: N_MIN."""
    q = dict(p, **{rate_name(controller): rate})
    s2 = sigma2(REF["noise"])
    lam = th.closed_form(controller, REF["c_init"], s2, q)
    if controller == "dep" or lam is None:
        return N_MIN
    n = min(N_MAX, 1.0 / (abs(lam) if lam != 0 else rate_unit(controller, rate, REF["noise"])))
    c, k = REF["c_init"], 0.0
    while k < n:                                    # even dynamics, steps of 1% of the run
        step = max(1.0, 0.01 * n)
        ev, lp = th.even_drift(controller, c, s2, q)
        if lp["gain"] >= th.GAIN_MAX:
            n = min(n, 0.8 * k)
            break
        c += ev[0] * step
        k += step
    return int(np.clip(round(n), N_MIN, N_MAX))


def conditions(spec, perturbations):
    """[(label, controller, params, rate, perturbation, c_init)] of a spec list."""
    out = []
    for label, ctrl, p, rates, cs in spec:
        for rate in rates:
            for pert in perturbations:
                for c in cs:
                    out.append((label, ctrl, p, rate, pert, c))
    return out


def symmetric_x0(c):
    """The loop's symmetric fixed point x* (x* = tanh(c x*)) for c > 1, else 0."""
    return float(th.fixed_point(c * np.eye(2), np.zeros(2), (1.0, 1.0))[0]) if c > 1 else 0.0


def seed_state(sim, snap, sign, c_init, controller, p):
    """The seeded snapshot: C += sign SEED_CJ J (J = [[0, -1], [1, 0]]) per env; for DEP also its
    C_upd, scaled so that the normalised C gets the same C_J."""
    s = {k: np.array(v, copy=True) for k, v in snap.items()}
    J = th.J2
    s["ctrl_C"] = s["ctrl_C"] + (sign * SEED_CJ)[:, None, None] * J
    if controller == "dep":
        g = 0.3 * p.get("synboost", 5.0)
        s["ctrl_C_upd"] = s["ctrl_C_upd"] + (sign * SEED_CJ * np.abs(c_init) / g)[:, None, None] * J
    return s


def run_batch(body, controller, conds, perts, seeds, seed, calls, extra=None):
    """One Simulation of len(conds) x 2 x seeds envs (condition, then +/- seed, then noise seed;
    the + and - envs of a noise seed share its noise). Returns (k, C, h): the records at calls
    k (k = 0 is the seeded state), C (T, E, 2, 2), h (T, E, 2)."""
    n = len(conds)
    cinit = np.repeat([c[5] for c in conds], 2 * seeds)
    noise = np.repeat([perts[c[4]]["noise"] for c in conds], 2 * seeds)
    nsec = np.repeat([perts[c[4]]["noise_seconds"] for c in conds], 2 * seeds)
    rate = np.repeat([c[3] for c in conds], 2 * seeds)
    sign = np.tile(np.repeat([1.0, -1.0], seeds), n)
    params = dict(c_init=cinit, noise=noise, noise_seconds=nsec, **{rate_name(controller): rate})
    for k, v in conds[0][2].items():
        params[k] = np.repeat([c[2].get(k, v) for c in conds], 2 * seeds)
    if body == "autistic":
        params.update(channels=2, a=1.0, x0=np.repeat([symmetric_x0(c[5]) for c in conds], 2 * seeds))
    params.update(extra or {})
    env_seed = np.tile(ts.env_seeds(seed, seeds), 2 * n)
    sim = ts.Simulation(body, envs=2 * n * seeds, seed=env_seed, controller=controller, params=params)
    s0 = sim.snapshot()
    sim.restore(seed_state(sim, s0, sign, cinit, controller, conds[0][2]))
    C0, h0 = sim.snapshot()["ctrl_C"], sim.snapshot()["ctrl_h"]
    every = max(1, calls // RECORDS)
    out = sim.run(steps=calls - calls % every, record=("controller",), record_every=every)
    k = np.concatenate([[0.0], np.round(out["time"] / sim.dt)])
    return k, np.concatenate([C0[None], out["C"]]), np.concatenate([h0[None], out["h"]])


def measure(k, C, h, seeds):
    """The measured numbers of one condition from its 2 x seeds envs (+ then -)."""
    cj = metrics.mirror_odd(C)
    resp = 0.5 * (cj[:, :seeds] - cj[:, seeds:])
    gr = metrics.growth_rate(k, resp)
    raw = metrics.growth_rate(k, np.concatenate([cj[:, :seeds], -cj[:, seeds:]], axis=1))
    chi = np.abs(metrics.chirality_late(C))
    per = gr["per_env"][np.isfinite(gr["per_env"])]
    even = (0.5 * (C[..., 0, 0] + C[..., 1, 1]).mean(axis=1), 0.5 * (C[..., 0, 1] + C[..., 1, 0]).mean(axis=1),
            0.5 * (h[..., 0] + h[..., 1]).mean(axis=1))
    return dict(lambda_J=gr["ensemble"], lambda_J_mean_curve=gr["mean_curve"],
                lambda_J_quartiles=[float(np.percentile(per, 25)), float(np.percentile(per, 75))] if len(per) else None,
                lambda_raw=raw["ensemble"], chirality_late=float(np.median(chi)),
                chirality_late_max=float(chi.max()), c_end=float(even[0][-1]), window=[gr["t0"], gr["t1"]],
                response_max=float(np.abs(resp).max())), even, resp


def theory(controller, p, rate, pert, c_init, k, even, resp, perts):
    """The theory's rate for one ideal-plant condition, fitted like the measurement (module
    docstring), and the measured rate on the same record. None where there is none."""
    q = dict(p, **{rate_name(controller): rate})
    pt = perts[pert]
    s2k = np.where(k * DT < pt["noise_seconds"] - 1e-9, sigma2(pt["noise"]), 0.0)
    cf = th.closed_form(controller, c_init, sigma2(pt["noise"]), q) if np.isinf(pt["noise_seconds"]) else None
    res = dict(closed_form=cf)
    if controller == "dep":
        # DEP's C is -g I whatever c_init; after a kick nothing drives C_upd and its phase stays
        lam = th.closed_form(controller, c_init, sigma2(pt["noise"]), q)
        if lam is not None and not np.isinf(pt["noise_seconds"]):
            lam = 0.0
        res.update(theory=lam, theory_end=float(k[-1]) if lam is not None else None,
                   why=None if lam is not None else "no theory for this DEP setting (the loop is not linear at x = 0)")
        res["lambda_J_cmp"] = None
        return res
    x0 = (symmetric_x0(c_init),) * 2
    try:
        cj_th, gain = th.predict(controller, k, even, s2k, q, j0=SEED_CJ, x0=x0)
    except th.TheoryError as err:
        res.update(theory=None, theory_end=None, why=str(err), lambda_J_cmp=None)
        return res
    valid = np.isfinite(cj_th)
    last = int(np.argmin(valid)) if not valid.all() else len(k)
    res["gain_max"] = float(np.nanmax(gain[:max(last, 1)]))
    if last < len(k) // 2 + 1:
        res.update(theory=None, theory_end=float(k[last - 1]) if last else 0.0,
                   why=f"the loop's gain reached {th.GAIN_MAX} at step {k[min(last, len(k) - 1)]:.0f} "
                       f"(before half the run)")
        res["lambda_J_cmp"] = None
        return res
    kk = k[:last]
    res.update(theory=metrics.growth_rate(kk, cj_th[:last])["ensemble"], theory_end=float(kk[-1]), why=None,
               lambda_J_cmp=metrics.growth_rate(kk, resp[:last])["ensemble"])
    res["theory_curve"] = cj_th[:last]
    return res


def run_part(body, spec, perts, seeds, seed, calls_of):
    """All conditions of a spec on one body: a batch per (label, rate)."""
    rows, curves = [], {}
    for label, ctrl, p, rates, cs in spec:
        for rate in rates:
            conds = [(label, ctrl, p, rate, pert, c) for pert in perts for c in cs]
            calls = calls_of(ctrl, p, rate)
            t0 = time.time()
            k, C, h = run_batch(body, ctrl, conds, perts, seeds, seed, calls)
            print(f"# {body} {label} {rate_name(ctrl)}={rate:g}: {C.shape[1]} envs x {calls} steps "
                  f"in {time.time() - t0:.1f} s", flush=True)
            for i, (_, _, _, _, pert, c) in enumerate(conds):
                sl = slice(2 * seeds * i, 2 * seeds * (i + 1))
                m, even, resp = measure(k, C[:, sl], h[:, sl], seeds)
                row = dict(body=body, rule=label, controller=ctrl, params=p, rate_name=rate_name(ctrl), rate=rate,
                           perturbation=pert, c_init=c, seeds=seeds, steps=int(k[-1]),
                           unit=rate_unit(ctrl, rate, perts[pert]["noise"]), **m)
                if body == "autistic":
                    t = theory(ctrl, p, rate, pert, c, k, even, resp, perts)
                    curve = t.pop("theory_curve", None)
                    row.update(t)
                    row["agrees"] = agrees(row)
                    curves[(label, rate, pert, c)] = (k, resp, curve)
                rows.append(row)
    return rows, curves


def agrees(row):
    """Measured against theory within TOL_REL |theory| + TOL_ABS unit (None without theory)."""
    if row.get("theory") is None:
        return None
    meas = row["lambda_J_cmp"] if row.get("lambda_J_cmp") is not None else row["lambda_J"]
    if meas is None or not np.isfinite(meas):
        return False
    return bool(abs(meas - row["theory"]) <= TOL_REL * abs(row["theory"]) + TOL_ABS * row["unit"])


def plot(rows, curves, path_png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from taichi_so.plots import save_figure

    fig, ax = plt.subplots(1, 3, figsize=(17, 5))
    ideal = [r for r in rows if r["body"] == "autistic" and r.get("theory") is not None]
    rules = sorted({r["rule"] for r in ideal})
    cmap = plt.get_cmap("tab10")
    for i, rule in enumerate(rules):
        rr = [r for r in ideal if r["rule"] == rule]
        x = [r["theory"] / r["unit"] for r in rr]
        y = [(r["lambda_J_cmp"] if r["lambda_J_cmp"] is not None else r["lambda_J"]) / r["unit"] for r in rr]
        ax[0].scatter(x, y, color=cmap(i % 10), label=rule, s=18)
    if ideal:
        lo = min(min(r["theory"] / r["unit"] for r in ideal), 0) - 0.1
        hi = max(r["theory"] / r["unit"] for r in ideal) * 1.1 + 0.1
        g = np.linspace(lo, hi, 50)
        ax[0].plot(g, g, "k-", lw=0.8)
        ax[0].fill_between(g, g - TOL_REL * np.abs(g) - TOL_ABS, g + TOL_REL * np.abs(g) + TOL_ABS, color="0.85")
    ax[0].set(xlabel="theory lambda_J / U", ylabel="measured lambda_J / U",
              title="ideal plant: measured vs linearised theory")
    ax[0].legend(fontsize=7)
    for i, ((label, rate, pert, c), (k, resp, curve)) in enumerate(list(curves.items())):
        if pert != "noise 0.05" or c != 0.6 and label != "dep g=0.6":
            continue
        col = cmap(sorted({key[0] for key in curves}).index(label) % 10)
        med = np.median(np.log(np.abs(resp) / SEED_CJ), axis=1)
        ax[1].plot(k, med, color=col, lw=1, label=f"{label} {rate:g}")
        if curve is not None:
            ax[1].plot(k[:len(curve)], np.log(np.abs(curve) / SEED_CJ), color=col, lw=1, ls="--")
    ax[1].set(xlabel="control step", ylabel="ln |response / seed| (median; dashed: theory)",
              title="ideal plant, noise 0.05, c_init 0.6")
    ax[1].legend(fontsize=6)
    tw = [r for r in rows if r["body"] == "twowheeled"]
    labels = [f"{r['rule']}\n{r['perturbation']} c{r['c_init']:g}" for r in tw]
    ax[2].barh(np.arange(len(tw)), [r["lambda_J"] * 100 for r in tw], color="tab:blue")
    ax[2].set_yticks(np.arange(len(tw)), labels, fontsize=5)
    ax[2].axvline(0, color="k", lw=0.8)
    ax[2].set(xlabel="lambda_J [1/s]", title="TWOWHEELED: growth rate of the seed's response")
    fig.tight_layout()
    return save_figure(fig, path_png)


def table(rows):
    """Markdown lines: rule, rate, perturbation, c_init, lambda_J measured, theory, agrees (x 1e-6 per step)."""
    out = ["| body | rule | rate | perturbation | c_init | lambda_J | theory | closed form at c_init | agrees | "
           "lambda_raw | chirality_late | c_end |", "|" + "---|" * 12]
    f = (lambda v: "n/a" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v * 1e6:.3g}")
    for r in rows:
        meas = r.get("lambda_J_cmp") if r.get("lambda_J_cmp") is not None else r["lambda_J"]
        out.append(f"| {r['body']} | {r['rule']} | {r['rate_name']} {r['rate']:g} | {r['perturbation']} | "
                   f"{r['c_init']:g} | {f(meas)} | {f(r.get('theory'))} | {f(r.get('closed_form'))} | "
                   f"{'-' if r.get('agrees') is None else ('yes' if r['agrees'] else 'NO')} | {f(r['lambda_raw'])} | "
                   f"{r['chirality_late']:.2g} | {r['c_end']:.3f} |")
    return out


def main(argv=None):
    ap = _cli.parser(__doc__, smoke="one ULR condition per body, 2 seeds, short runs (well under a minute)")
    _cli.add_sizes(ap, SEEDS, TW_SECONDS, seconds_help="simulated seconds of the TWOWHEELED runs")
    ap.add_argument("--part", choices=("ideal", "twowheeled", "both"), default="both",
                    help="which body to run (default both)")
    args = ap.parse_args(argv)
    seeds, seconds = _cli.sizes(args, (SEEDS, TW_SECONDS), (2, 20.0))
    t0 = time.time()
    rows, curves = [], {}
    if args.part in ("ideal", "both"):
        spec, perts = (SMOKE_IDEAL, SMOKE_PERT) if args.smoke else (IDEAL, tuple(PERTURBATIONS))
        calls_of = (lambda c, p, r: N_MIN) if args.smoke else run_calls
        r, curves = run_part("autistic", spec, {q: PERTURBATIONS[q] for q in perts}, seeds, args.seed, calls_of)
        rows += r
    if args.part in ("twowheeled", "both"):
        spec, perts = (SMOKE_TW, SMOKE_PERT) if args.smoke else (TWOWHEELED, tuple(TW_PERTURBATIONS))
        n = int(round(seconds / DT))
        r, _ = run_part("twowheeled", spec, {q: TW_PERTURBATIONS[q] for q in perts}, seeds, args.seed,
                        lambda c, p, rate: n)
        rows += r
    judged = [r for r in rows if r.get("agrees") is not None]
    grow = [r for r in rows if r["body"] == "twowheeled"]
    claims = {
        "theory": dict(claim="ideal plant: the measured lambda_J agrees with the linearised theory "
                             f"(within {TOL_REL:g} |theory| + {TOL_ABS:g} U)",
                       holds=sum(r["agrees"] for r in judged), of=len(judged)),
        "twowheeled_grows": dict(claim="TWOWHEELED: the seed's response grows (lambda_J > 0)",
                                 holds=sum(bool(r["lambda_J"] > 0) for r in grow), of=len(grow)),
    }
    for c in claims.values():
        c["verdict"] = "all" if c["holds"] == c["of"] else f"{c['of'] - c['holds']} not"
    result = dict(figure=NAME, seed_cj=SEED_CJ, dt=DT, seeds=seeds, tw_seconds=seconds,
                  tolerance=dict(rel=TOL_REL, abs=TOL_ABS), growth_window=metrics.GROWTH, gain_max=th.GAIN_MAX,
                  units="lambda per control step (x 100 for 1/s); unit U per step", rows=rows, claims=claims,
                  table=table(rows), wall_s=round(time.time() - t0, 1))
    os.makedirs(args.out, exist_ok=True)
    plot(rows, curves, os.path.join(args.out, NAME + ".png"))
    for line in result["table"]:
        print(line)
    return _cli.finish(args.out, NAME, result)


if __name__ == "__main__":
    main()
