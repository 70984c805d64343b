"""Shared by the HEXAPOD figures (fig11, fig12, fig13): the drop from a little above the ground
under each learning rule from C = 0, h = 0, with the feet's ground contact sampled along the
run, and the measures of swaying and jumping.

Rules, conditions and protocol are those of the HUMANOID learning figures (figures/_humanoid.py:
every rule at the paper's rate 0.001 and at its own default; paper protocol = noise 0.1 for the
first 5 s). The robot starts DROP m above its standing height and falls (the body's start pose).

Run: sensors and trunk pose recorded every COARSE_DT, the last WINDOW_S at every control step;
the feet's ground contact (Simulation.contact_points: a foot is down when the bottom of its
tarsus sphere is at or below the ground) sampled every FEET_COARSE_DT, in the window every
FEET_FINE_DT. Measures per env, with
thresholds fixed here before any run was judged (those of _humanoid for the joint pattern):
  airborne(t)   all six feet off the ground
  onset, window measures   as _humanoid.pattern_measures (the 18 joint sensors)
  sway          in the SWAY_S after the onset: phase-locked joints (lock > LOCK over that span
                of the coarse record) while airborne in fewer than AIR of its samples
  jump          in the last window: airborne in at least AIR of its samples, and the trunk
                height periodic (autocorrelation peak > PERIODIC)
  jump onset    the first time after which the airborne fraction of the last ROLL_S stays at
                least AIR to the end
  hip/knee spread, null   the row-profile structure of C at the end of the run and its
                shuffled null (fig13_hexapod_controller's docstring)
"""
from __future__ import annotations

import time

import numpy as np

from taichi_so.figures import _humanoid as hu
from taichi_so.figures import _modes
from taichi_so.figures import _twowheeled as tw

BODY = "hexapod"
HIPS, KNEES = slice(0, 12), slice(12, 18)     # C's hip (up/down, front/back) and knee blocks
SHUFFLES = 100
SWAY_S, AIR = 30.0, 0.05
FEET_COARSE_DT, FEET_FINE_DT = 1.0, 0.05     # s between feet samples before and in the window
THRESHOLDS = dict(hu.THRESHOLDS, sway_s=SWAY_S, airborne=AIR, feet_coarse_dt=FEET_COARSE_DT,
                  feet_fine_dt=FEET_FINE_DT)


def _feet(sim):
    m = sim.model
    owner = np.repeat(np.arange(m.nb), m.contact_count)
    return np.array([m.segment_names[b].startswith("tarsus") for b in owner])


def _sample(sim, feet):
    centres, radii = sim.contact_points()
    bottom = centres[:, :, 2] - radii
    return (bottom[:, feet] <= 0.0).sum(1)


def run_rule(body, rule, seeds, seconds, seed, protocol, extra=None, conds=None):
    """As _humanoid.run_rule, plus out['feet_down'] (time, env) at every record; conds: the
    [(key, params)] of the batch (default _humanoid.conditions(rule)); returns (sim, keys, coarse, fine)."""
    conds = conds or hu.conditions(rule)
    sim = hu.rule_batch(body, rule, conds, seeds, seed, dict(hu.START, **tw.protocol_setting(protocol), **(extra or {})))
    feet = _feet(sim)
    t0 = time.time()
    total = int(round(seconds / sim.dt))
    every = max(1, int(round(hu.COARSE_DT / sim.dt)))
    window = int(round(hu.WINDOW_S / sim.dt))

    def chunks(steps, k, record_every):
        """Run `steps` in calls of k steps (records every record_every); feet after each call."""
        parts, down, when = [], [], []
        for _ in range(steps // k):
            parts.append(sim.run(steps=k, record=("sensors", "base"), record_every=record_every))
            down.append(_sample(sim, feet))
            when.append(sim.time)
        out = {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
        out["feet_down"], out["feet_time"] = np.array(down), np.array(when)
        return out

    big = every * int(round(FEET_COARSE_DT / hu.COARSE_DT))
    lead = (total - window) - (total - window) % big
    coarse = chunks(lead, big, every)
    fine = chunks(total - lead, max(1, int(round(FEET_FINE_DT / sim.dt))), 1)
    print(f"# {body} {rule}: {sim.envs} envs x {seconds:g} s simulated in {time.time() - t0:.0f} s wall", flush=True)
    return sim, [k for k, _ in conds], coarse, fine


def hexapod_measures(sim, coarse, fine, sensors=None):
    """_humanoid.pattern_measures plus sway, jump and their times (module docstring)."""
    m = hu.pattern_measures(sim, coarse, fine, sensors)
    E = sim.envs
    air_c, air_f = coarse["feet_down"] == 0, fine["feet_down"] == 0
    t = coarse["time"]
    span = int(round(SWAY_S / hu.COARSE_DT))
    sway, sway_lock, sway_air = np.zeros(E, bool), np.full(E, np.nan), np.full(E, np.nan)
    for e in range(E):
        if not np.isfinite(m["onset"][e]):
            continue
        i0 = int(np.searchsorted(t, m["onset"][e]))
        seg = coarse["x"][i0:i0 + span, e:e + 1]
        if len(seg) < span // 2:
            continue
        _, _, period = _modes.periodicity(seg, hu.COARSE_DT)
        std = seg[:, 0].std(0)
        ref = int(np.argmax(std))
        active = np.nonzero(std >= hu.ACTIVE_FRACTION * std.max())[0]
        ph = [_modes.phase(seg[:, :, ref], seg[:, :, i], period, hu.COARSE_DT)[0] for i in active]
        sway_lock[e] = np.median(np.abs(np.cos(np.radians(ph))))
        tf = coarse["feet_time"]
        inside = (tf >= m["onset"][e]) & (tf < m["onset"][e] + SWAY_S)
        sway_air[e] = air_c[inside, e].mean() if inside.any() else np.nan
        sway[e] = sway_lock[e] > hu.LOCK and sway_air[e] < AIR
    height = fine["base_pos"][:, :, 2]
    h_acf = _modes.periodicity(height[:, :, None], sim.dt)[1]
    airborne = air_f.mean(0)
    jump = (airborne >= AIR) & (h_acf > hu.PERIODIC)
    jump_onset = _jump_onset(np.concatenate([coarse["feet_time"], fine["feet_time"]]),
                             np.concatenate([air_c, air_f]).astype(float))
    C = sim.snapshot()["ctrl_C"]
    rng = np.random.default_rng(0)
    for key, blk in (("hip", HIPS), ("knee", KNEES)):
        m[f"{key}_spread"] = np.array([spread(c[blk, blk]) for c in C])
        m[f"{key}_null"] = np.array([null_spread(c[blk, blk], rng) for c in C])
    m.update(sway=sway, sway_lock=sway_lock, sway_airborne=sway_air, airborne=airborne, height_acf=h_acf,
             height_std=height.std(0), jump=jump, jump_onset=jump_onset)
    return m


def figure(name, doc, claims, judge, argv=None, extra=None, body=BODY):
    """_humanoid.figure with the HEXAPOD's run (feet contact sampled) and measures."""
    return hu.figure(name, doc, body, claims, judge, argv, extra=extra, runner=run_rule, measure=hexapod_measures)


def _jump_onset(t, air):
    """The first sample time after which the airborne time fraction of the preceding ROLL_S
    (each sample weighted by its spacing) stays at least AIR to the end; nan: never."""
    dt = np.diff(t, prepend=t[0] - (t[1] - t[0]))
    c = np.concatenate([np.zeros((1, air.shape[1])), np.cumsum(air * dt[:, None], axis=0)])
    ct = np.concatenate([[0.0], np.cumsum(dt)])
    start = np.searchsorted(ct, ct[1:] - hu.ROLL_S)
    valid = ct[1:] >= hu.ROLL_S
    frac = (c[1:] - c[start]) / np.maximum(ct[1:] - ct[start], 1e-12)[:, None]
    out = np.full(air.shape[1], np.nan)
    for e in range(air.shape[1]):
        above = (frac[:, e] >= AIR) & valid
        if above[-1]:
            below = np.nonzero(~above)[0]
            out[e] = t[below[-1] + 1] if len(below) else t[0]
    return out


def profiles(B):
    return np.array([np.roll(B[i], -i)[1:] for i in range(B.shape[0])])


def spread(B):
    """The row-profile spread of a square block over its off-diagonal entries (module docstring)."""
    return spread_of_profiles(profiles(B))


def null_spread(B, rng):
    """The median spread of B with each row's off-diagonal entries shuffled."""
    prof = profiles(B)
    return float(np.median([spread_of_profiles(np.array([rng.permutation(r) for r in prof]))
                            for _ in range(SHUFFLES)]))


def spread_of_profiles(prof):
    """nan for a block without variation (C = 0 has no structure to speak of)."""
    total = prof.std()
    return float(prof.std(0).mean() / total) if total > 0 else float("nan")


def structure(C, seed=0):
    """Per env: (hip spread, hip null, knee spread, knee null) of C (env, motors, sensors)."""
    rng = np.random.default_rng(seed)
    out = np.zeros((len(C), 4))
    for e, c in enumerate(C):
        h, k = c[HIPS, HIPS], c[KNEES, KNEES]
        out[e] = spread(h), null_spread(h, rng), spread(k), null_spread(k, rng)
    return out
