"""The behaviour atlas (issue 29): per body, named presets of stages; a stage is one sweep per
learning rule (a batch has one controller) over the rule's readings, its rate, a perturbation
protocol and further axes, all fixed here in code before any run. Built on taichi_so.sweep:
batches, --ray, resume and the per-env results come from it; the atlas adds its own metrics
(env_metrics, called by sweep.run_batch through plan['metrics']) and one table.

    taichi-so atlas twowheeled --smoke --out runs/atlas_smoke
    taichi-so atlas twowheeled [--stage main|basin] [--batch 64] [--ray [ADDRESS]] --out runs/atlas
    taichi-so atlas hexapod --list

Files in OUT: atlas.json (the atlas's definition; the same atlas into the same OUT resumes it,
another one is an error), STAGE/RULE/ (one sweep each, sweep.py's files), results.csv (+
results.parquet with pyarrow; one row per env of every sweep) and summary.json (label shares,
alive counts, wall times and env-steps/s). Columns and their definitions: docs/atlas.md.
HUMANOID and HEXAPOD rows also carry their figures' claims and measures (fig8_/fig9_,
fig11_/fig12_ columns: figure_columns), computed by the figures' own functions and thresholds.
"""
from __future__ import annotations

import csv
import hashlib
import itertools
import json
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from . import files
from .errors import ParamError, TaichiSOError

# -- what is measured, fixed before any atlas run ------------------------------------------------
# The judged window is the last LATE of the run (as the figures judge it). C_motion needs C
# LAG_S before each window time, so recording starts LAG_S before the window (sweep's
# plan['record_from']); records are RECORD_DT apart.
LATE = 1.0 / 3.0
LAG_S = 10.0
RECORD_DT = 0.2
# alive: C still moves in the window, c_motion > ALIVE_C_MOTION (the value and lag of the
# figures' ALIVE['C_motion'], figures/_twowheeled.py). The figures also count varying sensors as
# alive; the atlas does not, since under a permanent noise the sensors always vary (uniform noise
# 0.003 alone has std 1.7e-3, above the figures' 1e-3): sensor_std is a column of its own.
ALIVE_C_MOTION = 1e-3
THRESHOLDS = dict(late=LATE, lag_s=LAG_S, record_dt=RECORD_DT, alive_c_motion=ALIVE_C_MOTION)

# -- the rules and their readings -----------------------------------------------------------------
RULE_ORDER = ("ulr", "pimax", "homeokinesis", "dep")
RATE = {"ulr": "eps", "pimax": "eps", "homeokinesis": "eps", "dep": "urate"}   # the 'eps' axis of each rule
READINGS = {       # rule -> reading name -> its parameters (figures/_twowheeled.RULES, plus homeokinesis)
    "ulr": {"measured": dict(delta_x=0), "propagated": dict(delta_x=2)},
    "pimax": {"xi-based": dict(delta_x=3), "footnote2": dict(delta_x=2)},
    "homeokinesis": {"time-loop": {}},
    "dep": {"plain": dict(chi_norm=0), "normalised": dict(chi_norm=1)},
}
ALL_READINGS = tuple((r, n) for r in RULE_ORDER for n in READINGS[r])       # the 7 readings
# TWOWHEELED's setting per rule (figures/_twowheeled.RULES' setting, less the grid's eps, c_init)
TWOWHEELED_SETTING = {"ulr": dict(beta=1.5, eps_A=0.1), "pimax": dict(beta=1.5), "homeokinesis": dict(eps_A=0.1),
                      "dep": {}}

# -- perturbation protocols: a kick of white sensor noise, then a permanent noise (or none) ---------
KICK = 0.1          # the paper protocol's noise level (LPZRobots' default), white uniform
PERTURBATIONS = {
    "kick5": dict(noise=KICK, noise_seconds=5.0, noise_after=0.0),        # the paper's protocol
    "kick60": dict(noise=KICK, noise_seconds=60.0, noise_after=0.0),
    "kick600": dict(noise=KICK, noise_seconds=600.0, noise_after=0.0),
    "noise0.003": dict(noise=KICK, noise_seconds=5.0, noise_after=0.003),  # kick, then permanent white noise
    "noise0.01": dict(noise=KICK, noise_seconds=5.0, noise_after=0.01),
    "noise0.05": dict(noise=KICK, noise_seconds=5.0, noise_after=0.05),
}


@dataclass(frozen=True)
class Stage:
    """One stage of an atlas: readings x eps x perturbations x axes (in this order, the last
    fastest) x seeds (fastest of all), each env `seconds` long; `sets` are fixed parameters."""
    name: str
    readings: tuple                 # ((rule, reading), ...)
    eps: tuple                      # the rule's rate (RATE: DEP's urate)
    perturbations: tuple            # names in PERTURBATIONS
    axes: tuple = ()                # ((simulation parameter, (values, ...)), ...)
    seeds: int = 8
    seconds: float = 3600.0
    sets: tuple = ()                # ((parameter, value), ...) for every env
    setting: str = "twowheeled"     # the rules' setting: 'twowheeled' (TWOWHEELED_SETTING) or 'defaults'
    seed: int = 1                   # the sweeps' seed (SEED; another seed gives fresh noise seeds)
    only: tuple = ()                # if given, the cells kept: ((rule, reading, eps, perturbation, *axis values), ...)

    def rules(self):
        """The rules with at least one cell (with `only`, a rule may have none)."""
        return [r for r in RULE_ORDER if any(rr == r for rr, _ in self.readings) and self.cells(r)]

    def cells(self, rule):
        """[(labels, params)] of the rule's cells: labels = (reading, eps, perturbation, *axis values)."""
        axes = [v for _, v in self.axes]
        out = []
        for (rr, reading), eps, pert, *vals in itertools.product(self.readings, self.eps, self.perturbations, *axes):
            if rr != rule or (self.only and (rule, reading, float(eps), pert, *map(float, vals)) not in self.only):
                continue
            p = dict(READINGS[rule][reading], **{RATE[rule]: eps}, **PERTURBATIONS[pert])
            p.update({name: v for (name, _), v in zip(self.axes, vals)})
            out.append(((reading, eps, pert, *vals), p))
        return out

    def envs(self):
        return sum(len(self.cells(r)) for r in self.rules()) * self.seeds


EPS_TW = (0.1, 0.03, 0.01, 0.003, 0.001)
EPS_LEGGED = (0.01, 0.003, 0.001)
LEGGED = dict(perturbations=("kick5", "noise0.003", "noise0.01", "noise0.05"), seeds=8, seconds=900.0,
              sets=(("c_init", 0.0), ("h_init", 0.0)), setting="defaults")   # Figs. 8, 11, 12: C = 0
# smoke: the figures' measures need at least their window and rolling span (figures/_humanoid.py:
# WINDOW_S + ROLL_S = 40 s, its sizes()' minimum); 60 s is the figures' own --smoke length
LEGGED_SMOKE = dict(LEGGED, perturbations=("kick5", "noise0.01"), seeds=1, seconds=60.0)
PRESETS = {
    "twowheeled": {
        "full": (
            Stage("main", ALL_READINGS, EPS_TW, tuple(PERTURBATIONS),
                  axes=(("c_init", (1.0, 1.2)), ("wheel_size", (1.0, 1.15)))),
            Stage("basin", ALL_READINGS, (0.003, 0.001), ("kick5",),
                  axes=(("c_init", (1.0, 1.1, 1.2, 1.5)), ("c_angle", (0.03, 0.1, 0.2, 0.3, 0.45, 0.6)))),
        ),
        "smoke": (
            Stage("main", (("ulr", "measured"), ("ulr", "propagated")), (0.01, 0.001), ("kick5", "noise0.01"),
                  axes=(("c_init", (1.0,)),), seeds=2, seconds=30.0),
            Stage("basin", (("ulr", "measured"),), (0.001,), ("kick5",),
                  axes=(("c_init", (1.2,)), ("c_angle", (0.1, 0.3))), seeds=2, seconds=30.0),
        ),
    },
    "humanoid": {
        "full": (Stage("main", ALL_READINGS, EPS_LEGGED, **LEGGED),),
        "smoke": (Stage("main", (("ulr", "measured"), ("ulr", "propagated")), (0.001,), **LEGGED_SMOKE),),
    },
    "hexapod": {
        "full": (Stage("main", ALL_READINGS, EPS_LEGGED, **LEGGED),),
        "smoke": (Stage("main", (("ulr", "measured"), ("ulr", "propagated")), (0.001,), **LEGGED_SMOKE),),
    },
}
# The embodiment stage (issue 29): around the regions where learning stays alive (ε = 0.01, DEP's
# urate 0.01; the paper's kick and a permanent noise 0.01, where every rule is alive in part), one
# body parameter varied at a time about its default (the default is each stage's own baseline):
# how strongly and how fast the motors act, the masses, where the axle sits, and the trunk's
# contact with the ground. Fixed before its runs, as are its verdicts: a value "moves" a rule
# reading where its alive share or a claim's share (CLAIMS) differs from the same stage's
# default by more than EMBODIMENT_SHIFT; the ground (trunk_roughness, wheel_size) "points to
# the ground" (issue 29: then add the friction pyramid) if such a move is a claim of Figs. 4-7
# held in more than MAJORITY of a cell's seeds.
EMBODIMENT_SHIFT = 0.25
EMBODIMENT_AXES = (
    ("motor_force", (0.5, 1.5, 5.0, 15.0)),           # torque cap [N m] (default 5)
    ("motor_gain", (2.0, 20.0, 200.0, 2000.0)),        # servo damping: how far the wheels lag (default 200)
    ("mass_factor", (0.3, 1.0, 3.0, 10.0)),            # trunk and wheel masses (default 1)
    ("fore_aft_ratio", (0.5, 1.5 / 1.75, 1.0, 2.0)),   # axle position (default 1; the paper's 1.5:1.75)
    ("trunk_roughness", (0.0, 0.8, 3.0, 10.0)),        # trunk-ground friction (default 0.8)
    ("wheel_size", (0.8, 1.0, 1.15, 1.5)),             # wheel radius / 0.25 m: the trunk's ground contact
)
PRESETS["twowheeled"]["embodiment"] = tuple(
    Stage(name, ALL_READINGS, (0.01,), ("kick5", "noise0.01"), axes=((name, values),))
    for name, values in EMBODIMENT_AXES)
SEED = 1            # every sweep's seed: env k of a sweep gets env_seeds(SEED, envs)[k]
BATCH = 64          # envs per batch by default (one compiled capacity, taichi_so/simulation.py)

# the table: labels, the grid in the atlas's terms, the sweep's columns, the metrics
LABELS = ("stage", "rule", "reading", "perturbation", "eps")
PROTOCOL_PARAMS = ("delta_x", "chi_norm", "noise", "noise_seconds", "noise_after")
ATLAS_METRICS = ("alive", "c_motion", "chirality", "sensor_periodicity", "sensor_std")
# the legged bodies' figure measures (figure_columns): per body, the columns in table order
FIGURE_METRICS = {
    "humanoid": ("fig8_emerges", "fig8_together", "fig8_symmetric", "fig8_onset", "fig8_amplitude", "fig8_acf",
                 "fig8_period_s", "fig8_phase_lock", "fig8_frequency_lock", "fig8_mirror_defect",
                 "fig9_emerges", "fig9_collective", "fig9_onset", "fig9_amplitude", "fig9_acf", "fig9_phase_lock",
                 "fig9_frequency_lock", "fig9_active_ratio"),
    "hexapod": ("fig11_sways", "fig11_onset", "fig11_sway_lock", "fig11_sway_airborne",
                "fig12_jumps", "fig12_after_sway", "fig12_airborne", "fig12_height_acf", "fig12_height_std",
                "fig12_jump_onset"),
}
FIGURE_CLAIMS = {"humanoid": ("fig8_emerges", "fig8_together", "fig8_symmetric", "fig9_emerges", "fig9_collective"),
                 "hexapod": ("fig11_sways", "fig12_jumps", "fig12_after_sway")}


# -- the per-env metrics (sweep.run_batch calls this through plan['metrics']) ---------------------

def env_metrics(out, i, dt, plan):
    """Env i's row from its own record (records dt apart, starting LAG_S before the window):
    sweep.env_metrics over the window (pattern, speed, ..., so2_index, rotation_angle) and
      c_motion            mean over the window's records t of ||C(t) - C(t - LAG_S)||_F (Frobenius,
                          C of any shape; NaN if no window record has one LAG_S before it)
      alive               c_motion > ALIVE_C_MOTION (learning still moves C)
      chirality           mean over the window of C_J / ||C||_F, C_J = (C21 - C12) / 2 (2 x 2 C only)
      sensor_periodicity  the autocorrelation peak (metrics.periodicity, lags 1 s to 60 s) of the
                          sensors smoothed over 1 s, over the window (as the figures' measure)
      sensor_std          the std over the window of each sensor (noise included), mean over sensors
    The window: the records at t >= plan['judge_from'] (the last LATE of the run)."""
    from . import metrics
    from .sweep import env_metrics as sweep_metrics

    t = np.asarray(out["time"], dtype=float)
    w0 = int(np.searchsorted(t, plan["judge_from"] - 1e-9 * max(1.0, plan["judge_from"])))
    row = sweep_metrics(out, i, dt, start=w0)
    C = np.asarray(out["C"][:, i], dtype=float) if "C" in out else None
    lag = int(round(LAG_S / dt))
    if C is not None:
        flat = C.reshape(len(t), -1)
        idx = np.arange(max(w0, lag), len(t))
        row["c_motion"] = float(np.linalg.norm(flat[idx] - flat[idx - lag], axis=-1).mean()) if len(idx) else np.nan
        row["alive"] = bool(row["c_motion"] > ALIVE_C_MOTION)
        if C.shape[-2:] == (2, 2):
            row["chirality"] = float(metrics.chirality(C[w0:]).mean())
    x = np.asarray(out["x"][w0:, i:i + 1], dtype=float)
    row["sensor_std"] = float(x.std(axis=0).mean())
    n = x.shape[0]
    xs = metrics.smooth(x, round(1.0 / dt))
    row["sensor_periodicity"] = float(metrics.periodicity(xs, int(1.0 / dt), min(int(60 / dt), n // 2 - 2))[0][0])
    if "figure" in out:                 # the legged bodies: their figures' measures (record_figures)
        row.update(figure_columns(plan["body"], out["figure"], i))
    return row


# -- the legged bodies: the figures' records and measures ------------------------------------------
# HUMANOID and HEXAPOD are judged as Figs. 8, 9 (figures/_humanoid.py, fig8_bungee_least_biased.py,
# fig9_fixed_trunk_back_joint.py) and Figs. 11, 12 (figures/_hexapod.py, fig11_hexapod_sway.py,
# fig12_hexapod_jump.py) judge their claims: their functions and thresholds, called on the
# figures' records of the same run. Their plans record with record_figures (sweep's
# plan['record']) from t = 0 (record_from 0): it runs the figure's run_rule schedule (coarse
# sensors and base every COARSE_DT up to the last WINDOW_S, then every control step; the
# HEXAPOD's feet sampled as _hexapod.run_rule samples them), and keeps of the same records the
# atlas's own ones (RECORD_DT apart from plan['atlas_from'] on, with C) for the columns above.
FIGURE_BODIES = tuple(FIGURE_METRICS)
FIG_KEYS = ("time", "base_pos", "base_quat", "base_vel", "base_angvel", "x")   # the figures' record ("sensors", "base")
FIG_CHUNK_S, FIG_FINE_CHUNK_S = 10.0, 1.0   # the HUMANOID's run in pieces of these before and in the window
                                            # (the figure runs each whole: the same steps, less memory)


def figure_schedule(body, dt, steps):
    """(every, piece, fine piece, lead) of a figure's run of `steps`: coarse records every `every`
    steps for the first `lead` steps (run in pieces of `piece`), then every step (in pieces of
    `fine piece`). HEXAPOD: _hexapod.run_rule's (feet sampled after each piece: every
    FEET_COARSE_DT, then every FEET_FINE_DT); HUMANOID: _humanoid.run_rule's two calls, in pieces
    of FIG_CHUNK_S and FIG_FINE_CHUNK_S. A one-line error where the run is too short for the figures' measures."""
    from taichi_so.figures import _hexapod as hx
    from taichi_so.figures import _humanoid as hu

    every = max(1, int(round(hu.COARSE_DT / dt)))
    window = int(round(hu.WINDOW_S / dt))
    if body == "hexapod":
        big = every * int(round(hx.FEET_COARSE_DT / hu.COARSE_DT))
        fine_k = max(1, int(round(hx.FEET_FINE_DT / dt)))
        lead = (steps - window) - (steps - window) % big
    else:
        big = every * max(1, int(round(FIG_CHUNK_S / hu.COARSE_DT)))
        fine_k = max(1, int(round(FIG_FINE_CHUNK_S / dt)))
        lead = (steps - window) - (steps - window) % every
    if steps * dt < hu.WINDOW_S + hu.ROLL_S - 1e-9 or lead <= 0 or (body == "hexapod" and (steps - lead) % fine_k):
        raise ParamError(f"atlas: {body} runs of {steps * dt:g} s do not fit its figures' records (at least "
                         f"{hu.WINDOW_S + hu.ROLL_S:g} s; HEXAPOD: whole {hx.FEET_FINE_DT:g} s feet samples)")
    return every, big, fine_k, lead


def record_figures(sim, steps, plan):
    """plan['record'] of the legged bodies: run `steps` from t = 0 as the body's figure runs
    (_humanoid.run_rule; HEXAPOD: _hexapod.run_rule, feet contact sampled after each piece) and
    return the atlas's records (every record_every steps after atlas_from: base, x, C) plus
    out['figure'] = dict(coarse, fine, model, sensor_names, dt, C_end) for figure_columns."""
    from taichi_so.figures import _hexapod as hx

    if sim.time != 0.0:
        raise ParamError("atlas: the figures' records start at t = 0 (plan record_from 0)")
    every, big, fine_k, lead = figure_schedule(plan["body"], sim.dt, steps)
    feet = hx._feet(sim) if plan["body"] == "hexapod" else None
    k = plan["record_every"]
    first = int(round(plan["atlas_from"] / sim.dt))      # as sweep.run_batch's record_from: records after it
    mine = []

    def part(n, piece, record_every):
        parts, down, when = [], [], []
        done = 0
        while done < n:
            m = min(piece, n - done)
            o = sim.run(steps=m, record=("sensors", "base", "controller"), record_every=record_every)
            done += m
            parts.append({key: o[key] for key in FIG_KEYS})
            step = np.rint(o["time"] / sim.dt).astype(np.int64)
            keep = (step % k == 0) & (step > first)
            if keep.any():
                mine.append({key: o[key][keep] for key in FIG_KEYS + ("C",) if key in o})
            if feet is not None:
                down.append(hx._sample(sim, feet))
                when.append(sim.time)
        rec = {key: np.concatenate([p[key] for p in parts]) for key in FIG_KEYS}
        if feet is not None:
            rec["feet_down"], rec["feet_time"] = np.array(down), np.array(when)
        return rec

    coarse = part(lead, big, every)
    fine = part(steps - lead, fine_k, 1)
    out = {key: np.concatenate([p[key] for p in mine]) for key in mine[0]}
    out["figure"] = dict(coarse=coarse, fine=fine, model=sim.model, sensor_names=list(sim.sensor_names), dt=sim.dt,
                         C_end=sim.snapshot()["ctrl_C"])
    return out


class _EnvView:
    """What the figures' measures read of a Simulation (sensor_names, model, dt, envs,
    snapshot()['ctrl_C']), for one env of a batch."""

    def __init__(self, fig, i):
        self.model, self.dt, self.envs = fig["model"], fig["dt"], 1
        self.sensor_names = list(fig["sensor_names"])
        self._C = fig["C_end"][i:i + 1]

    def snapshot(self):
        return {"ctrl_C": self._C}


def _env_records(rec, i):
    return {k: (v[:, i:i + 1] if np.ndim(v) >= 2 else v) for k, v in rec.items()}


def _num(v):
    v = np.asarray(v).reshape(-1)[0]
    return bool(v) if v.dtype == bool else float(v)


def figure_columns(body, fig, i):
    """Env i's columns of its body's figures (FIGURE_METRICS), from its own records alone: the
    figures' measures and judges called as the figure calls them (on a batch of this one env).
      HUMANOID  fig8_*: _humanoid.pattern_measures over all sensors, judged by fig8's judge:
                  emerges = onset found and the last WINDOW_S periodic (acf > PERIODIC,
                  amplitude > ONSET); together = emerges and phase and frequency lock > LOCK;
                  symmetric = emerges and mirror defect < MIRROR
                fig9_*: the same measures over fig9's LOWER sensors that the HUMANOID has (all but
                  back_side_bend, a joint of humanoid_fixed only); collective = emerges, together
                  and every lower sensor active (std >= ACTIVE_FRACTION x the largest: fig9's
                  judge); fig9_active_ratio = smallest / largest lower-sensor std in the window
      HEXAPOD   _hexapod.hexapod_measures, judged by fig11's and fig12's judges:
                  fig11_sways = in the SWAY_S after the onset, sway_lock > LOCK and
                  sway_airborne < AIR; fig12_jumps = airborne >= AIR in the last window and
                  height_acf > PERIODIC; fig12_after_sway = jumps, sways and onset < jump_onset
    Times in s (onset, jump_onset: NaN where none)."""
    from taichi_so.figures import _humanoid as hu

    sim = _EnvView(fig, i)
    coarse, fine = _env_records(fig["coarse"], i), _env_records(fig["fine"], i)
    s = slice(0, 1)
    row = {}
    if body == "humanoid":
        from taichi_so.figures import fig8_bungee_least_biased as f8
        from taichi_so.figures import fig9_fixed_trunk_back_joint as f9

        m = hu.pattern_measures(sim, coarse, fine)
        ok = f8.judge(m, sim, coarse, fine, s)
        row.update(fig8_emerges=ok["emerges"], fig8_together=ok["together"], fig8_symmetric=ok["symmetric"],
                   fig8_onset=m["onset"], fig8_amplitude=m["amplitude"], fig8_acf=m["acf"], fig8_period_s=m["period"],
                   fig8_phase_lock=m["phase_lock"], fig8_frequency_lock=m["frequency_lock"],
                   fig8_mirror_defect=m["mirror_defect"])
        lower = tuple(n for n in f9.LOWER if n in sim.sensor_names)
        m = hu.pattern_measures(sim, coarse, fine, lower)
        std = fine["x"][:, 0][:, [sim.sensor_names.index(n) for n in lower]].std(0)
        all_active = bool((std >= hu.ACTIVE_FRACTION * std.max()).all())      # fig9.judge's all_active
        row.update(fig9_emerges=m["emerged"], fig9_collective=m["emerged"] & m["together"] & all_active,
                   fig9_onset=m["onset"], fig9_amplitude=m["amplitude"], fig9_acf=m["acf"],
                   fig9_phase_lock=m["phase_lock"], fig9_frequency_lock=m["frequency_lock"],
                   fig9_active_ratio=std.min() / std.max() if std.max() > 0 else np.nan)
    elif body == "hexapod":
        from taichi_so.figures import _hexapod as hx
        from taichi_so.figures import fig11_hexapod_sway as f11
        from taichi_so.figures import fig12_hexapod_jump as f12

        m = hx.hexapod_measures(sim, coarse, fine)
        ok11, ok12 = f11.judge(m, sim, coarse, fine, s), f12.judge(m, sim, coarse, fine, s)
        row.update(fig11_sways=ok11["sways"], fig11_onset=m["onset"], fig11_sway_lock=m["sway_lock"],
                   fig11_sway_airborne=m["sway_airborne"], fig12_jumps=ok12["jumps"],
                   fig12_after_sway=ok12["after sway"], fig12_airborne=m["airborne"], fig12_height_acf=m["height_acf"],
                   fig12_height_std=m["height_std"], fig12_jump_onset=m["jump_onset"])
    return {k: _num(v) for k, v in row.items()}


# -- plans ----------------------------------------------------------------------------------------

def get_stages(body, preset="full", stages=None):
    """The stages of a body's preset (all, or those named in `stages`); one-line errors."""
    if body not in PRESETS:
        raise ParamError(f"atlas: body '{body}' has no atlas; allowed: {', '.join(PRESETS)}")
    if not isinstance(preset, str):      # explicit stages (the confirmation's)
        return [s for s in preset if not stages or s.name in stages]
    if preset not in PRESETS[body]:
        raise ParamError(f"atlas: --preset '{preset}' is not a preset of {body}; allowed: {', '.join(PRESETS[body])}")
    found = PRESETS[body][preset]
    names = [s.name for s in found]
    for s in stages or ():
        if s not in names:
            raise ParamError(f"atlas: --stage '{s}' is not a stage of {body} {preset}; allowed: {', '.join(names)}")
    return [s for s in found if not stages or s.name in stages]


def sweep_plan(body, stage, rule, batch=BATCH, threads=1):
    """The sweep of one rule of a stage: sweep.make_plan plus the atlas's window and metrics."""
    from . import sweep

    cells = stage.cells(rule)
    names = []
    for _, p in cells:
        names += [k for k in p if k not in names]
    default = _defaults(body, rule)
    grid = {k: np.repeat([p.get(k, default[k]) for _, p in cells], stage.seeds) for k in names}
    setting = TWOWHEELED_SETTING[rule] if stage.setting == "twowheeled" else {}
    sets = {k: v for k, v in dict(setting, **dict(stage.sets)).items() if k in default}
    plan = sweep.make_plan(body, grid, names, stage.seeds, sets, rule, stage.seed, stage.seconds,
                           max(1, int(round(RECORD_DT / _dt(body)))), batch=batch, threads=threads)
    judge_from = stage.seconds - stage.seconds * LATE
    record_dt = plan["record_every"] * _dt(body)       # the record at judge_from - LAG_S is the first one
    plan.update(record_from=round(max(0.0, judge_from - LAG_S - record_dt), 9), judge_from=judge_from,
                metrics="taichi_so.atlas:env_metrics")
    if body in FIGURE_BODIES:        # the figures' records from t = 0; the atlas's own from the same point
        figure_schedule(body, _dt(body), int(round(stage.seconds / _dt(body))))     # long enough: or one line
        plan.update(record_from=0.0, atlas_from=plan["record_from"], record="taichi_so.atlas:record_figures")
    return plan


def _defaults(body, rule):
    from . import bodies, controllers
    from .params import RUN_PARAMS

    out = {}
    for table in (bodies.get(body).PARAMS, RUN_PARAMS, controllers.make(rule).PARAMS):
        out.update({k: p.default for k, p in table.items()})
    return out


def _dt(body):
    from . import bodies
    from .params import RUN_PARAMS

    return float(getattr(bodies.get(body), "RUN_DEFAULTS", {}).get("dt", RUN_PARAMS["dt"].default))


def plans(body, preset="full", stages=None, batch=BATCH, threads=1):
    """[(stage, rule, plan)] of the atlas, in run order."""
    return [(s, r, sweep_plan(body, s, r, batch, threads)) for s in get_stages(body, preset, stages)
            for r in s.rules()]


def check(body, todo):
    """Every parameter of every plan against the body's and rule's tables, before any run."""
    from . import bodies, controllers
    from .params import resolve, tables_of

    for _, rule, plan in todo:
        resolve(plan["params"], tables_of(bodies.get(body), controllers.make(rule)), plan["envs"], where="atlas")


def atlas_key(todo):
    return hashlib.sha256(json.dumps([(s.name, r, {k: v for k, v in p.items() if k not in ("threads", "batch")})
                                      for s, r, p in todo], sort_keys=True).encode()).hexdigest()[:16]


# -- running and the table --------------------------------------------------------------------------

def _write(path, data: bytes):
    from .files import write_atomic

    write_atomic(path, data)


def _claim(out_dir, body, preset, stages, key):
    """Write atlas.json, or check that OUT holds this very atlas."""
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, "atlas.json")
    if os.path.exists(path):
        from .sweep import _read_json

        old = _read_json(path, "atlas definition")
        if old.get("key") != key:
            raise ParamError(f"out: {out_dir} holds another atlas ({old.get('body')} {old.get('preset')}, "
                             f"stages {', '.join(old.get('stages', []))}); pass a new --out or the same body, preset "
                             f"and stages to resume it")
        return
    _write(path, json.dumps(dict(body=body, preset=preset, stages=stages, key=key, thresholds=THRESHOLDS,
                                 perturbations=PERTURBATIONS, readings=READINGS, rate=RATE), indent=1).encode())


def run(body, out_dir, preset="full", stages=None, batch=BATCH, threads=1, ray_address=None, say=None,
        write=False):
    """Run (or resume) the atlas into out_dir; -> (rows, info). ray_address as sweep.run's. With
    write, results.csv/.parquet and summary.json are written too, under the folder's lock."""
    t0 = time.perf_counter()
    say = say or (lambda msg: None)
    todo = plans(body, preset, stages, batch, threads)
    check(body, todo)
    stage_names = list(dict.fromkeys(s.name for s, _, _ in todo))
    os.makedirs(out_dir, exist_ok=True)
    name = preset if isinstance(preset, str) else "confirm"
    with files.Lock(out_dir):            # one atlas writer per folder; each sweep below locks its own
        _claim(out_dir, body, name, stage_names, atlas_key(todo))
        rows, info = _run(body, out_dir, preset, stages, todo, ray_address, say)
        if write:
            paths = write_table(rows, out_dir)
            summ = summary(rows, info, body, name)
            summ["wall"] = time.perf_counter() - t0
            path = os.path.join(out_dir, "summary.json")
            _write(path, json.dumps(summ, indent=1).encode())
            say(f"wrote {', '.join(paths + [path])} ({len(rows)} envs, {summ['wall']:.1f} s)")
        return rows, info


def _run(body, out_dir, preset, stages, todo, ray_address, say):
    from . import sweep

    say(describe(body, preset, stages).replace("\n", "; ") + f"; into {out_dir}")
    ray_started = False
    if ray_address is not None:
        ray = sweep.require_ray()
        if not ray.is_initialized():      # one connection for all the sweeps
            ray.init(address=ray_address or None, include_dashboard=False, log_to_driver=False,
                     runtime_env={"env_vars": {k: v for k, v in os.environ.items() if k.startswith("TAICHI_SO_")}})
            ray_started = True
    rows, info = [], []
    try:
        for stage, rule, plan in todo:
            d = os.path.join(out_dir, stage.name, rule)
            n = len(sweep.batches(plan))
            say(f"{body} {stage.name} {rule}: {plan['envs']} envs x {stage.seconds:g} s in {n} batches of <= "
                f"{plan['batch']}")
            got, diverged, meta = sweep.run(plan, d, ray_address=ray_address,
                                            progress=lambda done, total, wall: say(f"  batches {done}/{total}  "
                                                                                   f"{wall:.1f} s"))
            rows += table_rows(stage, rule, plan, got)
            steps = int(round(stage.seconds / _dt(body)))
            ran_envs = meta["ran"] * plan["envs"] / max(n, 1)
            info.append(dict(stage=stage.name, rule=rule, envs=plan["envs"], batches=n, ran=meta["ran"],
                             wall=meta["wall"], env_steps_per_s=ran_envs * steps / meta["wall"] if meta["ran"] else None,
                             diverged=len(diverged)))
    finally:
        if ray_started:
            ray.shutdown()
    return rows, info


def table_rows(stage, rule, plan, rows):
    """The sweep's rows as atlas rows: labels of their cell, the grid in the atlas's terms."""
    cells = stage.cells(rule)
    out = []
    for r in rows:
        labels, _ = cells[r["env"] // plan["seeds"]]
        reading, eps, pert, *vals = labels
        row = dict(stage=stage.name, rule=rule, reading=reading, perturbation=pert, eps=float(eps))
        row.update({name: float(v) for (name, _), v in zip(stage.axes, vals)})
        row.update({k: r[k] for k in PROTOCOL_PARAMS if k in r})
        row.update({k: v for k, v in r.items() if k not in row and k != RATE[rule]})
        out.append(row)
    return out


def columns(rows):
    from . import sweep

    present = set().union(*(r.keys() for r in rows)) if rows else set()
    figure = [m for ms in FIGURE_METRICS.values() for m in ms]
    axes = [k for r in rows for k in r if k not in LABELS and k not in PROTOCOL_PARAMS
            and k not in sweep.COLUMNS and k not in sweep.METRICS and k not in figure]
    fixed = list(LABELS) + list(dict.fromkeys(axes)) + [k for k in PROTOCOL_PARAMS if k in present]
    return fixed + list(sweep.COLUMNS) + [m for m in sweep.METRICS if m in present] + [m for m in figure
                                                                                       if m in present]


def write_table(rows, out_dir):
    """results.csv (floats as repr) and results.parquet where pyarrow is present; -> the paths."""
    from .sweep import write_rows

    return write_rows(rows, columns(rows), out_dir)


def summary(rows, info, body, preset):
    """Per stage, rule and reading: env count, label shares, alive count; and the sweeps' timings."""
    from . import metrics

    groups = {}
    for r in rows:
        groups.setdefault((r["stage"], r["rule"], r["reading"]), []).append(r)
    shares = []
    for (stage, rule, reading), rs in groups.items():
        labels = [r["pattern"] for r in rs]
        shares.append(dict(stage=stage, rule=rule, reading=reading, envs=len(rs),
                           labels={lab: round(labels.count(lab) / len(rs), 4) for lab in metrics.LABELS
                                   if lab in labels},
                           alive=sum(bool(r.get("alive")) for r in rs)))
        claims = [c for c in FIGURE_CLAIMS.get(body, ()) if any(c in r for r in rs)]
        if claims:                   # the legged bodies: how many envs each figure claim holds in
            shares[-1]["claims"] = {c: sum(r.get(c) in (True, "True") for r in rs) for c in claims}
    out = dict(body=body, preset=preset, thresholds=THRESHOLDS, shares=shares, sweeps=info)
    if body in FIGURE_BODIES:        # the figures' thresholds of the fig*_ columns
        from taichi_so.figures import _hexapod as hx
        from taichi_so.figures import _humanoid as hu

        out["figure_thresholds"] = dict(hx.THRESHOLDS if body == "hexapod" else hu.THRESHOLDS)
    return out


# -- candidates and their confirmation ---------------------------------------------------------------
# Fixed before any atlas run was read (issue 29, "Confirmation"). A claim holds in a cell when its
# label is that of more than MAJORITY of the cell's seeds; a candidate cell (> 4 of 8) is re-run
# with CONFIRM_SEEDS fresh seeds (sweep seed CONFIRM_SEED instead of the atlas's 1), TWOWHEELED
# for 3600 s, and the claim is confirmed where it holds there in more than MAJORITY of them.
MAJORITY = 0.5


def _label(*labels):
    return lambda r: r["pattern"] in labels


def _true(column):
    return lambda r: str(r.get(column)) == "True"


def _everywhere(r):
    return True


CLAIMS = {        # body -> claim -> (does it hold in a row, which rows it is judged on)
    "twowheeled": {
        "CP": (_label("circular pattern"), _everywhere),                        # Figs. 4 B, 5, 7 (1.15)
        "aligned": (_label("aligned pattern"), _everywhere),                   # Fig. 7 (size 1.1)
        "irregular": (_label("irregular"), lambda r: float(r["eps"]) > 0.01 and r["stage"] == "main"),  # Fig. 4 A
    },
    # the legged bodies: the figures' own judges (figure_columns), one claim per FIGURE_CLAIMS column
    **{body: {c: (_true(c), _everywhere) for c in cols} for body, cols in FIGURE_CLAIMS.items()},
}
CELL_KEYS = ("stage", "rule", "reading", "eps", "perturbation")
CELL_AXES = ("c_init", "wheel_size", "c_angle") + tuple(n for n, _ in EMBODIMENT_AXES if n != "wheel_size")
CONFIRM_SEEDS = 16
CONFIRM_SEED = 2
CONFIRM_SECONDS = {"twowheeled": 3600.0}


def read_table(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def cell_of(r):
    """The cell of a table row: CELL_KEYS and the axes it has (a dict of strings)."""
    return {k: str(r[k]) for k in CELL_KEYS + CELL_AXES if r.get(k) not in (None, "")}


def candidates(rows, body="twowheeled"):
    """[dict(claim, cell, holds, of)] of the cells where one of the body's CLAIMS holds in more than
    MAJORITY of the seeds."""
    groups = {}
    for r in rows:
        groups.setdefault(tuple(sorted(cell_of(r).items())), []).append(r)
    found = []
    for key, rs in groups.items():
        for claim, (test, where) in CLAIMS[body].items():
            if not where(rs[0]):
                continue
            holds = sum(test(r) for r in rs)
            if holds > MAJORITY * len(rs):
                found.append(dict(claim=claim, cell=dict(key), holds=holds, of=len(rs)))
    return found


def confirm_stages(body, atlas_dir):
    """(stages, found): one stage per atlas stage that has candidate cells, holding only those cells,
    CONFIRM_SEEDS fresh seeds each; found = candidates(atlas_dir/results.csv)."""
    from .sweep import _read_json

    path = os.path.join(atlas_dir, "results.csv")
    if not os.path.exists(path) or not os.path.exists(os.path.join(atlas_dir, "atlas.json")):
        raise ParamError(f"atlas: --confirm {atlas_dir} is not a finished atlas (no results.csv or atlas.json)")
    old = _read_json(os.path.join(atlas_dir, "atlas.json"), "atlas definition")
    if old.get("body") != body:
        raise ParamError(f"atlas: --confirm {atlas_dir} is an atlas of {old.get('body')}, not {body}")
    found = candidates(read_table(path), body)
    stages = []
    for st in get_stages(body, old["preset"], old.get("stages")):
        keep = {(c["cell"]["rule"], c["cell"]["reading"], float(c["cell"]["eps"]), c["cell"]["perturbation"],
                 *[float(c["cell"][a]) for a, _ in st.axes]) for c in found if c["cell"]["stage"] == st.name}
        if keep:
            stages.append(Stage(f"confirm_{st.name}", st.readings, st.eps, st.perturbations, st.axes,
                                seeds=CONFIRM_SEEDS, seconds=CONFIRM_SECONDS.get(body, st.seconds), sets=st.sets,
                                setting=st.setting, seed=CONFIRM_SEED, only=tuple(sorted(keep))))
    return stages, found


def confirmation(found, rows, body="twowheeled"):
    """Each candidate with its count over the confirmation's seeds: holds_confirm, of_confirm, confirmed."""
    out = []
    for c in found:
        cell = dict(c["cell"], stage="confirm_" + c["cell"]["stage"])
        rs = [r for r in rows if all(str(r.get(k, "")) == v for k, v in cell.items())]
        test, _ = CLAIMS[body][c["claim"]]
        holds = sum(test(r) for r in rs)
        out.append(dict(c, holds_confirm=holds, of_confirm=len(rs), confirmed=bool(rs) and holds > MAJORITY * len(rs)))
    return out


# -- the embodiment stage's verdicts (EMBODIMENT_SHIFT, fixed with the stage) -----------------------

def embodiment_effects(rows):
    """Per embodiment stage (its parameter), rule reading, perturbation and value: the alive share
    and each TWOWHEELED claim's share (CLAIMS' tests, on every row) over the cell's seeds; the
    shifts from the same stage's default value; moves = a shift > EMBODIMENT_SHIFT; majority =
    the claims held in more than MAJORITY of the seeds. Returns (cells, verdicts): verdicts names,
    per parameter, the readings moved, and `ground` (trunk_roughness or wheel_size gives a claim in
    a majority of seeds where its default gives it in none: then the ground points to itself)."""
    default = _defaults("twowheeled", "ulr")
    axes = dict(EMBODIMENT_AXES)
    groups = {}
    for r in rows:
        if r["stage"] in axes:
            groups.setdefault((r["stage"], r["rule"], r["reading"], r["perturbation"], float(r[r["stage"]])),
                              []).append(r)
    cells = []
    for (name, rule, reading, pert, value), rs in groups.items():
        share = dict(alive=sum(str(r["alive"]) == "True" for r in rs) / len(rs))
        for claim, (test, _) in CLAIMS["twowheeled"].items():
            share[claim] = sum(test(r) for r in rs) / len(rs)
        cells.append(dict(parameter=name, rule=rule, reading=reading, perturbation=pert, value=value,
                          seeds=len(rs), share=share, majority=[c for c in CLAIMS["twowheeled"]
                                                                 if share[c] > MAJORITY]))
    base = {(c["parameter"], c["rule"], c["reading"], c["perturbation"]): c for c in cells
            if c["value"] == default[c["parameter"]]}
    verdicts = {name: [] for name in axes}
    ground = []
    for c in cells:
        b = base.get((c["parameter"], c["rule"], c["reading"], c["perturbation"]))
        c["shift"] = {k: c["share"][k] - b["share"][k] for k in c["share"]} if b else {}
        c["moves"] = [k for k, v in c["shift"].items() if abs(v) > EMBODIMENT_SHIFT]
        if c["moves"]:
            verdicts[c["parameter"]].append(f"{c['rule']} {c['reading']} {c['perturbation']} at {c['value']:g}: "
                                            + ", ".join(f"{k} {c['shift'][k]:+.2f}" for k in c["moves"]))
        if c["parameter"] in ("trunk_roughness", "wheel_size") and b and any(
                k in c["majority"] and b["share"][k] == 0 for k in CLAIMS["twowheeled"]):
            ground.append(f"{c['parameter']} {c['value']:g}: {c['rule']} {c['reading']} {c['perturbation']}")
    return cells, dict(moved=verdicts, ground=ground)


def write_embodiment(rows, out_dir, say):
    """embodiment.json and embodiment.md: every cell's shares, its shifts from the default, the verdicts."""
    cells, verdicts = embodiment_effects(rows)
    claims = ["alive"] + list(CLAIMS["twowheeled"])
    lines = ["| parameter | value | rule | reading | perturbation | " + " | ".join(claims) + " | moves |",
             "|" + "---|" * (len(claims) + 6)]
    for c in sorted(cells, key=lambda c: (c["parameter"], c["rule"], c["reading"], c["perturbation"], c["value"])):
        lines.append(f"| {c['parameter']} | {c['value']:g} | {c['rule']} | {c['reading']} | {c['perturbation']} | "
                     + " | ".join(f"{c['share'][k]:.2f}" for k in claims) + " | " + ", ".join(c["moves"]) + " |")
    lines += ["", "Moved (a share shifted by more than %g from the default value):" % EMBODIMENT_SHIFT]
    for name, moved in verdicts["moved"].items():
        lines.append(f"- {name}: " + ("; ".join(moved) if moved else "none"))
    lines.append("- the ground points to itself: " + ("; ".join(verdicts["ground"]) if verdicts["ground"] else "no"))
    _write(os.path.join(out_dir, "embodiment.json"), json.dumps(dict(cells=cells, verdicts=verdicts,
                                                                      shift=EMBODIMENT_SHIFT), indent=1).encode())
    _write(os.path.join(out_dir, "embodiment.md"), ("\n".join(lines) + "\n").encode())
    say(f"embodiment verdicts: {os.path.join(out_dir, 'embodiment.md')}")


# -- command line ---------------------------------------------------------------------------------

def write_confirmation(conf, out_dir, say):
    """confirmation.json and confirmation.md (the table) into out_dir."""
    keys = [k for k in CELL_KEYS + CELL_AXES if any(k in c["cell"] for c in conf)]
    lines = ["| claim | " + " | ".join(keys) + " | atlas | confirmation | confirmed |",
             "|" + "---|" * (len(keys) + 4)]
    for c in conf:
        lines.append(f"| {c['claim']} | " + " | ".join(c["cell"].get(k, "") for k in keys)
                     + f" | {c['holds']}/{c['of']} | {c['holds_confirm']}/{c['of_confirm']} | "
                     + ("yes" if c["confirmed"] else "no") + " |")
    _write(os.path.join(out_dir, "confirmation.json"), json.dumps(conf, indent=1).encode())
    _write(os.path.join(out_dir, "confirmation.md"), ("\n".join(lines) + "\n").encode())
    say(f"{sum(c['confirmed'] for c in conf)} of {len(conf)} candidate cells confirmed; "
        f"{os.path.join(out_dir, 'confirmation.md')}")


def add_parser(subparsers):
    """`taichi-so atlas BODY ...` on an argparse subparsers object; its func is main."""
    from .cli import positive_int

    ap = subparsers.add_parser(
        "atlas", help="the behaviour atlas: every learning rule reading over a body's preset grids",
        description="Runs a body's atlas preset (docs/atlas.md): per stage one sweep per learning rule over its "
                    "readings, rate, perturbation protocol and the stage's axes, in batches (here, or as Ray tasks "
                    "with --ray), bitwise the same however it is split; writes results.csv (one row per env) and "
                    "summary.json into --out. The same command into the same --out resumes it.")
    ap.add_argument("body", help=f"one of {', '.join(PRESETS)}")
    ap.add_argument("--preset", default=None, help="full (default), smoke, or (twowheeled) embodiment")
    ap.add_argument("--smoke", action="store_true", help="the smoke preset: a small grid, well under a minute")
    ap.add_argument("--stage", action="append", metavar="NAME", help="run only this stage (repeatable)")
    ap.add_argument("--list", action="store_true", help="print the preset's stages and sizes, run nothing")
    ap.add_argument("--confirm", metavar="ATLAS_DIR",
                    help=f"re-run the candidate cells of a finished atlas (a claim in more than half its seeds) with "
                         f"{CONFIRM_SEEDS} fresh seeds; writes confirmation.json and .md into --out")
    ap.add_argument("--batch", type=positive_int, default=BATCH, help=f"envs per batch (default {BATCH})")
    ap.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                    help="run the batches as Ray tasks: alone, a local cluster; 'auto' or HOST:PORT joins one")
    ap.add_argument("--threads", type=positive_int, default=None, help="CPU threads (per Ray task: default 1)")
    ap.add_argument("--out", default=None, help="output directory (default out/atlas_BODY[_smoke])")
    ap.set_defaults(func=main)
    return ap


def describe(body, preset, stages=None):
    lines = []
    for s in get_stages(body, preset, stages):
        axes = "; ".join(f"{n} {', '.join(f'{v:g}' for v in vals)}" for n, vals in s.axes)
        lines.append(f"{body} {preset if isinstance(preset, str) else 'confirm'} {s.name}: {len(s.readings)} readings x eps {', '.join(f'{e:g}' for e in s.eps)} "
                     f"x perturbation {', '.join(s.perturbations)}" + (f" x {axes}" if axes else "")
                     + f" x {s.seeds} seeds = {s.envs()} envs x {s.seconds:g} s")
    return "\n".join(lines)


def main(args) -> int:
    """The atlas command; one-line errors (exit 2) for a bad body, preset, stage or --out."""
    from . import init, runtime, sweep

    def say(msg):
        print(f"taichi-so atlas: {msg}", file=sys.stderr, flush=True)

    try:
        if args.smoke and args.preset not in (None, "smoke"):
            raise ParamError(f"atlas: --smoke and --preset '{args.preset}' contradict each other; give one")
        preset = "smoke" if args.smoke else (args.preset or "full")
        found = None
        if args.confirm:
            if args.smoke or args.preset:
                raise ParamError("atlas: --confirm takes its cells from the atlas it is given; drop --smoke/--preset")
            preset, found = confirm_stages(args.body, args.confirm)
            if not preset:
                print(f"taichi-so atlas: {args.confirm} has no candidate cell (no claim in more than half of a cell's "
                      f"seeds): nothing to confirm", file=sys.stderr)
                return 0
        listing = describe(args.body, preset, args.stage)
        if args.list:
            print(listing)
            return 0
        out = args.out or (os.path.join(args.confirm, "confirm") if args.confirm else
                           os.path.join("out", f"atlas_{args.body}" + ("_smoke" if preset == "smoke" else "")))
        if args.ray is None:
            if args.threads or not runtime.is_initialised():    # a caller's Taichi is kept as it is
                init(threads=args.threads)
        else:
            sweep.require_ray()
        rows, _ = run(args.body, out, preset, args.stage, batch=args.batch, threads=args.threads or 1,
                      ray_address=args.ray, say=say, write=True)
        if preset == "embodiment" and args.body == "twowheeled":
            write_embodiment([{k: str(v) for k, v in r.items()} for r in rows], out, say)
        if found is not None:
            write_confirmation(confirmation(found, [{k: str(v) for k, v in r.items()} for r in rows], args.body),
                               out, say)
        return 0
    except TaichiSOError as err:
        print(f"taichi-so: {err}", file=sys.stderr)
        return 2
