"""Videos of the HUMANOID and HEXAPOD experiments (the paper's videos S1, S4-S8 and S10): one seed
per claimed behaviour, re-simulated alone and drawn by `taichi-so animate` (the ray-cast renderer,
with the controller's C, h and the sensor and motor traces under the body).

Each video names a figure, one of its claims and the condition it was judged in. The seed is the
first one in which the claim held, read from the figure's JSON in --figures (each claim lists
the seeds where it holds, `envs`); when the JSON is missing, or the claim held in no seed, the
video shows the condition's first seed and says so. The env is rebuilt alone from the figure's
own setting and its noise seed (ts.env_seeds(1, 16)[seed]): results are bitwise the same at
every batch size, so it is the very run that was judged. Phases with another bungee (fig1,
Sect. 7.3) move the state between simulations by snapshot/restore, as the figure scripts do.
The last CLIP_S seconds of every phase are recorded at FPS frames per second and drawn.

    taichi-so figure videos [--smoke] [--only S8 ...] [--figures DIR] [--out DIR]

Writes DIR/<video>_<figure>.mp4 (--format gif: .gif; the run logs beside them) and DIR/videos.json: per video the
figure, claim, seed, whether the claim holds in it, and the wall times.
"""
from __future__ import annotations

import dataclasses
import json
import os
import time

import numpy as np

import taichi_so as ts
from taichi_so.figures import _cli
from taichi_so.figures import _humanoid as hu
from taichi_so.figures import _twowheeled as tw
from taichi_so.figures import fig1_braitenberg_man as fig1
from taichi_so.figures import fig14_reward_forward as fig14
from taichi_so.figures import sect7_3_start_in_mode as sect7_3

FPS, CLIP_S, SEEDS, SEED = 10.0, 20.0, hu.SEEDS, 1
SMOKE = dict(seconds=3.0, clip=1.0)
PAPER = dict(hu.START, **tw.protocol_setting("paper"))
HANG, STAND = dict(bungee_k=fig1.HANG_K), dict(bungee_k=fig1.STAND_K)   # fig1/Sect. 7.3's hang and stand phases


@dataclasses.dataclass
class Video:
    figure: str
    claim: str                 # key in the figure JSON's claims
    body: str
    controller: str
    params: dict
    phases: tuple = ((hu.SECONDS, {}),)     # (seconds, body parameters of the phase)
    what: str = ""
    holds: object = None       # figure JSON -> bool per seed of the condition, for JSONs whose claims lack `envs`


VIDEOS = {
    "S1": Video("fig1_braitenberg_man", "rmp", "humanoid", "fixed",
                dict(fig1.SETTING, c=fig1.C_RUN),
                ((fig1.SECONDS, HANG), (fig1.PHASE_S, STAND), (fig1.PHASE_S, HANG)),
                what="the Braitenberg man's running motion pattern: hung, standing, hung again",
                holds=lambda d: _rows(d["per_env"]["hang"]["running"], 3)),       # c = -1.2 is the 4th coupling
    "S4": Video("fig8_bungee_least_biased", "dep urate=0.001: emerges", "humanoid", "dep", dict(PAPER, urate=0.001),
                what="the least biased start on the bungee: a whole-body pattern",
                holds=lambda d: _rows(d["per_env"]["dep"]["emerged"], 0)),
    "S5": Video("fig10_yaw_sensor", "dep urate=0.1 (default): loops", "humanoid_rot", "dep", dict(PAPER, urate=0.1),
                what="the lateral-axis rotation sensor: looping (DEP's own rate; at 0.001 the trunk loops in 1 seed)",
                holds=lambda d: _rows(d["per_env"]["dep"]["pose_turns"], 1) >= 1.0),
    "S6": Video("sect7_3_start_in_mode", "ulr eps=0.001: resumes", "humanoid", "ulr",
                dict(sect7_3.START, eps=hu.PAPER_RATE),
                ((sect7_3.SECONDS, HANG), (sect7_3.PHASE_S, STAND), (sect7_3.PHASE_S, HANG)),
                what="started in the running pattern with learning on: hung, standing, hung again"),
    "S7": Video("fig11_hexapod_sway", "dep urate=0.001: sways", "hexapod", "dep", dict(PAPER, urate=0.001),
                ((60.0, {}),), what="the hexapod's first minute after the drop (the swaying phase)"),
    "S8": Video("fig12_hexapod_jump", "dep urate=0.001: jumps", "hexapod", "dep", dict(PAPER, urate=0.001),
                what="the hexapod's jumping pattern",
                holds=lambda d: _rows(d["per_env"]["dep"]["jump"], 0)),
    "S10": Video("fig14_reward_forward", "dep: forward jumping", "hexapod", "dep",
                 dict(PAPER, urate=0.001, reward_gain=fig14.KAPPA),
                 what="jumping guided by the forward-velocity reward",
                 holds=lambda d: _rows(d["per_env"]["dep"]["plain"]["jump"], 1)
                 & (np.asarray(d["per_env"]["dep"]["forward_gain"]) >= fig14.FORWARD_MIN)),
}


def _rows(values, condition):
    """The seeds of condition `condition` (SEEDS envs each) of a per-env list."""
    return np.asarray(values)[condition * SEEDS:(condition + 1) * SEEDS]


def figure_json(figdir, v):
    """(path, claim, JSON) of the figure's JSON that holds the claim (the all-rules file or the
    rule's own), or Nones."""
    for stem in (v.figure, f"{v.figure}_{v.controller}"):
        path = os.path.join(figdir, stem + ".json")
        if os.path.exists(path):
            with open(path) as fh:
                d = json.load(fh)
            if v.claim in d.get("claims", {}):
                return path, d["claims"][v.claim], d
    return None, None, None


def choose(figdir, v):
    """(seed index, holds, note)."""
    path, c, d = figure_json(figdir, v)
    if c is None:
        return 0, None, f"no {v.figure} JSON with claim '{v.claim}' in {figdir}: the first seed"
    if "envs" not in c and v.holds is not None:     # written before claims listed their seeds
        ok = np.asarray(v.holds(d), dtype=bool)
        if len(ok) != SEEDS or int(ok.sum()) != c["holds"]:
            return 0, None, f"{path}: its per-env numbers do not give the claim's count: the first seed"
        c = dict(c, envs=np.nonzero(ok)[0].tolist())
    if "envs" not in c and c.get("holds") in (0, c.get("of")):      # in no seed, or in every seed
        c = dict(c, envs=list(range(c["of"])) if c["holds"] else [])
    if "envs" not in c:
        return 0, None, f"{path} predates per-seed claims: the first seed"
    if not c["envs"]:
        return 0, False, f"the claim held in no seed of {path}: the first seed"
    return int(c["envs"][0]), True, f"the first seed where the claim holds ({path})"


def run(v, seed_index, out_dir, name, seconds=None, clip=CLIP_S):
    """Simulate the env alone through its phases; write its log; returns (log path, wall s,
    diverged envs)."""
    env_seed = ts.env_seeds(SEED, SEEDS)[seed_index]
    t0, sim, parts = time.time(), None, []
    for sec, body_params in v.phases:
        sec = seconds or sec
        nxt = ts.Simulation(v.body, envs=1, seed=[env_seed], controller=v.controller, params=dict(v.params, **body_params))
        if sim is not None:
            nxt.restore(sim.snapshot())
        sim = nxt
        every = max(1, int(round(1.0 / (FPS * sim.dt))))
        total, shown = int(round(sec / sim.dt)), int(round(min(clip, sec) / sim.dt)) // every * every
        sim.run(steps=total - shown, record=())
        parts.append(sim.run(steps=shown, record=("base", "joints", "sensors", "motors", "controller"),
                             record_every=every))
    series = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    log = os.path.join(out_dir, name + ".npz")
    from taichi_so.logs import write_log
    write_log(log, sim, series, extra=dict(video=name, figure=v.figure, claim=v.claim, seed_index=seed_index))
    return log, time.time() - t0, dict(sim.diverged)


def main(argv=None):
    from taichi_so.video import write_video

    ap = _cli.parser(__doc__, out=os.path.join(_cli.OUT, "videos"), smoke=f"S1 only, {SMOKE['seconds']:g} s per phase, for the tests",
                     resumes=False)
    ap.add_argument("--only", nargs="+", choices=sorted(VIDEOS), help="these videos (default all)")
    ap.add_argument("--figures", default=os.path.join("figures", "out"), help="where the figure JSONs are")
    ap.add_argument("--format", choices=("mp4", "gif"), default="mp4", help="video format (default mp4)")
    args = ap.parse_args(argv)
    names = args.only or (["S1"] if args.smoke else list(VIDEOS))
    os.makedirs(args.out, exist_ok=True)
    index = {}
    for key in names:
        v = VIDEOS[key]
        s, holds, note = choose(args.figures, v)
        name = f"{key}_{v.figure}"
        seconds, clip = (SMOKE["seconds"], SMOKE["clip"]) if args.smoke else (None, CLIP_S)
        log, sim_wall, diverged = run(v, s, args.out, name, seconds, clip)
        t0 = time.time()
        gif = write_video(log, os.path.join(args.out, f"{name}.{args.format}"), fps=FPS, every_record=True,
                          panel=True)
        index[key] = dict(figure=v.figure, claim=v.claim, what=v.what, body=v.body, controller=v.controller,
                          params=v.params, phases=v.phases, seed_index=s, env_seed=int(ts.env_seeds(SEED, SEEDS)[s]),
                          holds=holds, note=note, log=log, video=gif, simulate_wall_s=sim_wall,
                          render_wall_s=time.time() - t0, diverged=diverged)
        print(f"{key} {v.figure} ({v.claim}): seed {s}, {note}; {gif}", flush=True)
    _cli.write_json(os.path.join(args.out, "videos.json"), index)
    return index


if __name__ == "__main__":
    main()
