"""One tiled video of an atlas (taichi-so atlas BODY): one tile per behaviour label found in its
results.csv (rest, spin, circle, straight, circular pattern, aligned pattern, irregular), each
showing the first env of the table with that label over the last seconds of its run, seen from
above with its path, labelled with the label, the rule and reading, the rate and the perturbation.

The env is not hand-picked: it is the first row of results.csv with the label (table order). It is
re-run alone from its sweep's plan (STAGE/RULE/plan.json: its per-env parameters, and its noise
seed env_seeds(plan seed, envs)[env], the seed sweep.run_batch gave it): a run is a pure function
of its parameters and seed, whatever batch it runs in (README, "Replaying a pattern found in a
sweep"). The chosen envs of one rule run together in one Simulation (per-env parameters), one
Simulation per rule; each runs unrecorded up to the last --seconds and records 'base' and 'joints'
there. Each replay must end bitwise in the final C and base position that its atlas batch saved
(STAGE/RULE/batches/NNNN_state.npz): anything else is a one-line error, not a video.

The frames are drawn as `taichi-so animate --grid` draws them (taichi_so.scene.Scene,
taichi_so.render's Renderer and cameras, taichi_so.video's writer and labels: the frame loop of
video.write_video), with each tile's own label, blank tiles where the labels do not fill the grid,
one frame per record (every round(1 / (fps dt)) steps, played in real time).

    taichi-so figure atlas_video --atlas runs/atlas [--seconds 60] [--camera top] [--out DIR]
    taichi-so figure atlas_video --smoke      # runs the atlas's smoke preset (~20 s), then a 2 s video

Writes OUT/atlas_video.mp4, the run logs OUT/atlas_video_RULE.npz (`taichi-so animate` and `view`
read them) and OUT/atlas_video.json: per label the chosen row's fields, its plan, batch and index
in it, the replay's check, and the wall times.
"""
from __future__ import annotations

import json
import math
import os
import time

import numpy as np

from taichi_so.figures import _cli

NAME = "atlas_video"
SECONDS, SMOKE_SECONDS = 60.0, 2.0
FPS = 15.0
TILE = (320, 240)
CAMERA = "top"          # the TWOWHEELED labels are paths: the whole path of the window, from above


def first_of_each_label(rows):
    """{label: (row index, row)}: the first row of the table with each label found, in
    metrics.LABELS order."""
    from taichi_so import metrics

    first = {}
    for k, r in enumerate(rows):
        first.setdefault(r["pattern"], (k, r))
    unknown = sorted(set(first) - set(metrics.LABELS))
    if unknown:
        raise SystemExit(f"taichi-so figure {NAME}: results.csv has labels {', '.join(unknown)} that "
                         f"metrics.LABELS does not know")
    return {lab: first[lab] for lab in metrics.LABELS if lab in first}


def env_of(atlas_dir, row, body, plans):
    """The row's env in its sweep: dict(plan, plan_path, env, batch, index in the batch, seed,
    params, state_path); a one-line error where the row and its sweep disagree."""
    from taichi_so.simulation import env_seeds
    from taichi_so.sweep import batches

    d = os.path.join(atlas_dir, row["stage"], row["rule"])
    path = os.path.join(d, "plan.json")
    if path not in plans:
        if not os.path.exists(path):
            raise SystemExit(f"taichi-so figure {NAME}: {path} is missing (the sweep of {row['stage']} {row['rule']})")
        with open(path) as fh:
            plans[path] = json.load(fh)
    plan = plans[path]
    env, k = int(row["env"]), int(row["batch"])
    spans = batches(plan)
    if plan["body"] != body or not 0 <= k < len(spans) or not spans[k][0] <= env < spans[k][1]:
        raise SystemExit(f"taichi-so figure {NAME}: {path}: env {env} of batch {k} ({body}) is not in this sweep")
    seed = int(env_seeds(plan["seed"], plan["envs"])[env])
    if seed != int(row["env_seed"]):
        raise SystemExit(f"taichi-so figure {NAME}: {path}: env {env} has seed {seed}, results.csv says "
                         f"{row['env_seed']}")
    return dict(plan=plan, plan_path=path, env=env, batch=k, index=env - spans[k][0], seed=seed,
                params={n: float(v[env]) for n, v in plan["params"].items()},
                state_path=os.path.join(d, "batches", f"{k:04d}_state.npz"))


def _state(path, cache):
    if path not in cache:
        if not os.path.exists(path):
            raise SystemExit(f"taichi-so figure {NAME}: {path} is missing (the batch's final state)")
        with np.load(path, allow_pickle=False) as z:
            cache[path] = {k: z[k] for k in z.files}
    return cache[path]


def tile_label(label, row):
    """The tile's text: the label; rule, reading and rate; stage, perturbation and the axes."""
    from taichi_so.atlas import CELL_AXES, RATE

    axes = "".join(f", {a} {float(row[a]):g}" for a in CELL_AXES if row.get(a) not in (None, ""))
    return (f"{label}\n{row['rule']} {row['reading']}  {RATE.get(row['rule'], 'eps')} {float(row['eps']):g}\n"
            f"{row['stage']}: {row['perturbation']}{axes}")


def replay(atlas_dir, chosen, seconds, fps, out_dir, say):
    """Re-run the chosen envs (one Simulation per rule), check each against its batch's final
    state, write one log per rule; -> ([(log, [label, ...])], {label: check}, wall s)."""
    import taichi_so as ts
    from taichi_so.logs import write_log

    t0 = time.perf_counter()
    body = _atlas_body(atlas_dir)
    plans, states, groups = {}, {}, {}
    for lab, (k, row) in chosen.items():
        e = env_of(atlas_dir, row, body, plans)
        groups.setdefault((e["plan"]["controller"], e["plan"]["seconds"]), []).append((lab, e))
    logs, checks = [], {}
    for (controller, run_s), members in groups.items():
        names = list(dict.fromkeys(n for _, e in members for n in e["params"]))
        params = {}
        for n in names:        # a parameter one env's sweep does not set: the value its batch ran with
            params[n] = np.array([e["params"][n] if n in e["params"] else
                                  float(_state(e["state_path"], states)["param/" + n][e["index"]]) for _, e in members])
        sim = ts.Simulation(body, envs=len(members), seed=[e["seed"] for _, e in members], controller=controller,
                            params=params)
        every = max(1, int(round(1.0 / (fps * sim.dt))))
        total = int(round(run_s / sim.dt))
        shown = min(total, int(round(min(seconds, run_s) / sim.dt))) // every * every
        if shown < 2 * every:
            raise SystemExit(f"taichi-so figure {NAME}: --seconds {seconds:g} shows fewer than 2 frames at {fps:g} fps")
        say(f"{controller}: {len(members)} envs x {run_s:g} s ({', '.join(lab for lab, _ in members)}), "
            f"the last {shown * sim.dt:g} s recorded")
        sim.run(steps=total - shown, record=())
        series = sim.run(steps=shown, record=("base", "joints"), record_every=every)
        end = sim.snapshot()
        for i, (lab, e) in enumerate(members):
            st = _state(e["state_path"], states)
            same = {key: bool(np.asarray(end[key][i]).tobytes() == np.asarray(st["state/" + key][e["index"]]).tobytes())
                    for key in ("ctrl_C", "base_pos")}
            if not all(same.values()):
                key = next(k for k, v in same.items() if not v)
                diff = float(np.max(np.abs(np.asarray(end[key][i], float) - st["state/" + key][e["index"]])))
                what = {"ctrl_C": "C", "base_pos": "base position"}[key]
                raise SystemExit(f"taichi-so figure {NAME}: the replay of '{lab}' ({e['plan_path']} env {e['env']}, "
                                 f"seed {e['seed']}) does not end in its batch's final state ({what} differs by "
                                 f"{diff:.3g} from {e['state_path']}): not the same env")
            checks[lab] = dict(plan=e["plan_path"], env=e["env"], batch=e["batch"], index_in_batch=e["index"],
                               env_seed=e["seed"], state=e["state_path"], final_C_bitwise=same["ctrl_C"],
                               final_base_pos_bitwise=same["base_pos"],
                               final_C=np.asarray(end["ctrl_C"][i]).tolist(),
                               diverged_step=int(sim.diverged.get(i, -1)))
        log = os.path.join(out_dir, f"{NAME}_{controller}.npz")
        write_log(log, sim, series, extra=dict(figure=NAME, atlas=os.path.abspath(atlas_dir),
                                               labels=[lab for lab, _ in members]))
        logs.append((log, [lab for lab, _ in members]))
    return logs, checks, time.perf_counter() - t0


def _atlas_body(atlas_dir):
    path = os.path.join(atlas_dir, "atlas.json")
    if not os.path.exists(path):
        raise SystemExit(f"taichi-so figure {NAME}: --atlas {atlas_dir} has no atlas.json (run `taichi-so atlas BODY "
                         f"--out {atlas_dir}` first)")
    with open(path) as fh:
        return json.load(fh)["body"]


def grid_of(n):
    """(columns, rows) for n tiles: one row up to 3, else two."""
    rows = 1 if n <= 3 else 2
    return math.ceil(n / rows), rows


def draw(logs, order, texts, out, fps_hint, camera=CAMERA, tile=TILE, progress=None):
    """The tiled video: tiles in `order` (labels), each from its log's env; one frame per record.
    -> (path, frames, fps)."""
    from PIL import Image, ImageDraw

    from taichi_so.render import Renderer, camera_path
    from taichi_so.scene import Scene
    from taichi_so.video import _text, _Writer

    scenes, where = [], {}
    for log, labs in logs:
        scenes.append(Scene(log, envs=range(len(labs)), every_record=True))
        where.update({lab: (len(scenes) - 1, i) for i, lab in enumerate(labs)})
    nx, ny = grid_of(len(order))
    tw, th = tile
    W, H = nx * tw, ny * th
    n = min(len(sc.times) for sc in scenes)
    step = float(np.median(np.diff(scenes[0].times))) if n > 1 else 1.0 / fps_hint
    fps = 1.0 / step                                        # real time: one frame per record
    renderers = [Renderer(sc) for sc in scenes]
    cams = {lab: camera_path(scenes[s], i, camera, aspect=tw / th) for lab, (s, i) in where.items()}
    ends = {round(float(sc.times[n - 1]), 9) for sc in scenes}
    writer = _Writer(out, (W, H), fps)
    chunk = max(1, 64 // len(order))
    try:
        for f0 in range(0, n, chunk):
            fr = list(range(f0, min(n, f0 + chunk)))
            views = {}
            for s, (sc, rend) in enumerate(zip(scenes, renderers)):
                pairs = [(f, lab) for f in fr for lab in order if where[lab][0] == s]
                if pairs:
                    got = rend.views([where[lab][1] for _, lab in pairs], [f for f, _ in pairs],
                                     np.stack([cams[lab][f] for f, lab in pairs]), (tw, th))
                    views.update(zip(pairs, got))
            for f in fr:
                frame = np.full((H, W, 3), 255, np.uint8)
                for t, lab in enumerate(order):
                    r, c = divmod(t, nx)
                    frame[r * th:(r + 1) * th, c * tw:(c + 1) * tw] = views[(f, lab)]
                img = Image.fromarray(frame)
                d = ImageDraw.Draw(img)
                for t, lab in enumerate(order):
                    r, c = divmod(t, nx)
                    _text(d, (c * tw + 4, r * th + 4), texts[lab])
                t_now = float(scenes[0].times[f])
                stamp = (f"t = {t_now:.1f} s" if len(ends) == 1 else
                         f"end - {float(scenes[0].times[n - 1]) - t_now:.1f} s")
                _text(d, (W - 8 - d.textlength(stamp), 4), stamp)
                writer.add(np.asarray(img))
            if progress:
                progress(fr[-1] + 1, n)
    except BaseException:
        writer.abort()
        raise
    writer.close()
    return out, n, fps


def main(argv=None):
    ap = _cli.parser(__doc__, out=None, smoke=f"run the atlas's smoke preset (~20 s) into OUT/atlas_smoke, then a "
                                              f"{SMOKE_SECONDS:g} s video", resumes=False)
    ap.add_argument("--atlas", default=None, help="an atlas folder (atlas.json, results.csv, STAGE/RULE sweeps)")
    ap.add_argument("--seconds", type=float, default=None,
                    help=f"the last simulated seconds shown (default {SECONDS:g}; --smoke {SMOKE_SECONDS:g})")
    ap.add_argument("--camera", default=CAMERA, choices=("top", "follow", "fixed"),
                    help="top (default: the whole path of the window), follow or fixed")
    ap.add_argument("--fps", type=float, default=FPS, help=f"frames per simulated second, about (default {FPS:g})")
    args = ap.parse_args(argv)
    seconds = args.seconds if args.seconds is not None else SMOKE_SECONDS if args.smoke else SECONDS
    if not seconds > 0 or not args.fps > 0:
        raise SystemExit(f"taichi-so figure {NAME}: --seconds and --fps must be > 0")

    def say(msg):
        print(f"{NAME}: {msg}", flush=True)

    t0 = time.perf_counter()
    rows, _, out = _cli.atlas_input(args, NAME)
    path = os.path.join(args.atlas, "results.csv")
    chosen = first_of_each_label(rows)
    if not chosen:
        raise SystemExit(f"taichi-so figure {NAME}: {path} has no rows")
    t1 = time.perf_counter()
    logs, checks, sim_wall = replay(args.atlas, chosen, seconds, args.fps, out, say)
    texts = {lab: tile_label(lab, r) for lab, (_, r) in chosen.items()}
    t2 = time.perf_counter()
    video, frames, fps = draw(logs, list(chosen), texts, os.path.join(out, NAME + ".mp4"), args.fps,
                              camera=args.camera)
    render_wall = time.perf_counter() - t2
    nx, ny = grid_of(len(chosen))
    say(f"wrote {video}: {nx}x{ny} tiles of {TILE[0]}x{TILE[1]}, {frames} frames at {fps:.3g} fps "
        f"(replay {sim_wall:.1f} s, render {render_wall:.1f} s)")
    result = dict(figure=NAME, atlas=args.atlas, body=_atlas_body(args.atlas), seconds=seconds, video=video,
                  logs=[log for log, _ in logs], grid=[nx, ny], tile=list(TILE), frames=frames, fps=fps,
                  camera=args.camera, labels=list(chosen),
                  chosen={lab: dict(row_index=k, row=r, tile=texts[lab].split("\n"), replay=checks[lab])
                          for lab, (k, r) in chosen.items()},
                  wall=dict(atlas_s=t1 - t0, replay_s=sim_wall, render_s=render_wall),
                  claims={"replays": dict(claim="each tile's replay ends bitwise in its atlas batch's final C and "
                                                "base position", holds=len(checks), of=len(chosen),
                                          verdict="holds")})
    return _cli.finish(out, NAME, result)


if __name__ == "__main__":
    main()
