"""The plumbing every figure script shares: its command line and its tail (the JSON of the
numbers written atomically, the PNG, the printed verdicts).

    ap = _cli.parser(__doc__)                       # --smoke, --out
    _cli.add_sizes(ap, seeds=16, seconds=600.0)     # --seeds, --seconds, --seed
    args = ap.parse_args(argv)
    seeds, seconds = _cli.sizes(args, (16, 600.0), smoke=(2, 60.0))
    ...
    _cli.finish(args.out, stem, result, fig)         # writes stem.json, stem.png; prints the claims

A claim is a dict with `claim` (its text, if the key does not say it), and `holds`, `of`,
`verdict` when it is judged over seeds; `text` instead of a verdict for a measured quantity.
"""
from __future__ import annotations

import argparse
import json
import os

import numpy as np

OUT = os.path.join("figures", "out")


RESUME_DIR = ".resume"


class _Parser(argparse.ArgumentParser):
    """parse_args also turns on the resumable runs (taichi_so/store.py's memo) in OUT/.resume,
    unless --no-resume: a script killed at any moment and started again with the same arguments
    finds the pieces of its runs that were done and gives the same numbers, bit for bit."""

    resumes = True

    def parse_args(self, *a, **k):
        from taichi_so import store

        args = super().parse_args(*a, **k)
        if self.resumes and getattr(args, "out", None) and not getattr(args, "no_resume", False):
            store.set_memo_dir(os.path.join(args.out, RESUME_DIR))
        return args


def parser(doc, out=OUT, smoke="a few seconds and small batches, for the tests", resumes=True):
    """The script's parser, described by the first paragraph of its docstring, with --smoke, --out
    and (where the script resumes: its runs go through _Parser's memo) --no-resume."""
    ap = _Parser(description=(doc or "").strip().split("\n\n")[0])
    ap.resumes = resumes
    ap.add_argument("--smoke", action="store_true", help=smoke)
    ap.add_argument("--out", default=out, help=f"output folder (default {out or 'the input folder'})")
    if resumes:
        ap.add_argument("--no-resume", action="store_true",
                        help=f"do not keep the runs' pieces in OUT/{RESUME_DIR} (by default a killed script, started "
                             f"again, continues where it was)")
    return ap


def add_sizes(ap, seeds, seconds, seeds_help="seeds per condition", seconds_help="simulated seconds"):
    ap.add_argument("--seeds", type=int, default=None, help=f"{seeds_help} (default {seeds})")
    ap.add_argument("--seconds", type=float, default=None, help=f"{seconds_help} (default {seconds:g})")
    ap.add_argument("--seed", type=int, default=1, help="base seed of the noise")


def sizes(args, full, smoke, min_seconds=0.0):
    """(seeds, seconds): the arguments, else smoke's or full's (seeds, seconds); one-line error
    unless seeds >= 1 and seconds > min_seconds."""
    seeds = args.seeds if args.seeds is not None else smoke[0] if args.smoke else full[0]
    seconds = args.seconds if args.seconds is not None else smoke[1] if args.smoke else full[1]
    if seeds < 1 or not seconds > min_seconds:
        raise SystemExit(f"taichi-so figure: --seeds must be >= 1 and --seconds > {min_seconds:g}, "
                         f"got {seeds} and {seconds:g}")
    return seeds, seconds


def jsonable(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_text(path, text):
    """Write text to path atomically (a temporary file beside it, then a rename)."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path + ".tmp", "w") as fh:
        fh.write(text)
    os.replace(path + ".tmp", path)


def atomic_image(img, path):
    """Save a PIL image to path atomically (the format from the extension)."""
    tmp = path + ".tmp" + os.path.splitext(path)[1]
    img.save(tmp)
    os.replace(tmp, path)


def write_json(path, result):
    write_text(path, json.dumps(result, indent=1, default=jsonable))


def finish(out_dir, stem, result, fig=None, print_json=False):
    """The tail of a figure script: out_dir/stem.json (atomic), out_dir/stem.png from fig, then
    one printed line per claim in result['claims'] (or the whole JSON). Returns result."""
    from taichi_so import store
    from taichi_so.plots import save_figure

    os.makedirs(out_dir, exist_ok=True)
    write_json(os.path.join(out_dir, stem + ".json"), result)
    if fig is not None:
        save_figure(fig, os.path.join(out_dir, stem + ".png"))
    if store.memo_dir() is not None:
        hits, runs = store.forget()
        if hits:
            print(f"# resumed: {hits} of {runs} run pieces were read from {os.path.join(out_dir, RESUME_DIR)}")
    if print_json:
        print(json.dumps(result, indent=1, default=jsonable))
    for k, c in result.get("claims", {}).items():
        text = f"claim {k}: {c['claim']}:" if "claim" in c else f"claim {k}:"
        if "holds" in c and "of" in c:
            print(f"{text} {c['holds']}/{c['of']} {c.get('verdict', '')}".rstrip())
        else:
            print(f"{text} {c.get('verdict', c.get('text', ''))}".rstrip())
    return result


def atlas_input(args, figure, default=None):
    """The atlas folder a figure reads: --atlas (else `default`); with --smoke the atlas's smoke
    preset is run first into OUT/atlas_smoke. -> (rows of its results.csv, its body, the output
    folder: --out, else the atlas folder). One-line errors for a missing folder or table."""
    import json

    from taichi_so import atlas

    if args.smoke:
        args.out = args.out or OUT
        args.atlas = args.atlas or os.path.join(args.out, "atlas_smoke")
        atlas.run("twowheeled", args.atlas, "smoke", write=True)
    args.atlas = args.atlas or default
    if not args.atlas:
        raise SystemExit(f"taichi-so figure {figure}: give --atlas DIR (a folder written by taichi-so atlas BODY)")
    path = os.path.join(args.atlas, "results.csv")
    if not os.path.exists(path):
        raise SystemExit(f"taichi-so figure {figure}: --atlas {args.atlas} has no results.csv (run `taichi-so atlas "
                         f"BODY --out {args.atlas}` first)")
    body = "twowheeled"
    if os.path.exists(os.path.join(args.atlas, "atlas.json")):
        with open(os.path.join(args.atlas, "atlas.json")) as fh:
            body = json.load(fh).get("body", body)
    out = args.out or args.atlas
    os.makedirs(out, exist_ok=True)
    return atlas.read_table(path), body, out
