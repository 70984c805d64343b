"""The claims of the TWOWHEELED figures side by side for each learning rule: one markdown table
per figure from the JSON the figure scripts wrote (holds / seeds per claim and rule), and one
of how alive learning is per condition and rule.

The figure scripts name a claim after the rule's readings and rate parameter ('A measured
eps=0.1' for the ULR, 'A xi-based eps=0.1' for PiMax, 'A plain urate=0.1' for DEP). Here the
first and second reading of each rule become R1 and R2 and the rate is written eps, so one row
holds the same claim for every rule; the legend under each table says what R1 and R2 are.
Nothing is run: it reads DIR/NAME_RULE[_PROTOCOL].json and writes DIR/claims_table[_PROTOCOL].md.

    taichi-so figure claims_table [--dir figures/out] [--protocol paper|noisy|kick60|...|noise0.05]
"""
import json
import os
import re

from taichi_so.figures import _cli
from taichi_so.figures import _twowheeled as tw

FIGURES = ("fig4_learning_rates", "fig5_controller_matrix", "fig6_learning_on_off", "fig7_embodiment",
           "wheel_size_sweep", "so2_sensitivity")


def generic(key, readings, rate):
    """The claim key with the rule's reading names as R1, R2 and its rate parameter as eps."""
    for i, name in enumerate(readings):
        key = re.sub(rf"(?<![\w-]){re.escape(name)}(?![\w-])", f"R{i + 1}", key)
    return key.replace(f"{rate}=", "eps=")


def load(directory, name, rule, protocol):
    path = os.path.join(directory, f"{name}_{rule}{tw.protocol_suffix(protocol)}.json")
    if not os.path.exists(path):
        return None
    with open(path) as fh:
        return json.load(fh)


def tables(directory, protocol="paper", smoke_ok=False):
    """The markdown text for every figure that has at least one rule's JSON."""
    parts = []
    for name in FIGURES:
        runs = {r: load(directory, name, r, protocol) for r in tw.CONTROLLERS}
        runs = {r: d for r, d in runs.items() if d is not None}
        if not runs:
            continue
        rules = list(runs)
        rows, live = {}, {}
        for r, d in runs.items():
            readings, rate = list(d["readings"]), d["rate_parameter"]
            for key, c in d["claims"].items():
                if key.startswith(tw.ALIVE_CLAIM):
                    continue
                rows.setdefault(generic(key, readings, rate), {})[r] = f"{c['holds']}/{c['of']}"
            for key, c in (d.get("conditions") or d.get("by_condition") or {}).items():
                live.setdefault(generic(key, readings, rate), {})[r] = alive_cell(c, d, key)
        first = next(iter(runs.values()))
        secs = first.get("seconds", first.get("learn_seconds"))
        secs = f", {secs:g} s" if isinstance(secs, (int, float)) else ""
        parts.append(f"### {name} ({first['seeds']} seeds{secs}, {protocol} protocol)\n")
        if rows:
            parts.append(_table("claim", rules, rows))
        if live:
            parts.append("Learning alive in the last third: alive / seeds (of them: C still moving, sensors "
                         "still varying) · median C motion per 10 s · median sensor std (window; full-rate tail):\n")
            parts.append(_table("condition", rules, live))
        legend = "; ".join(f"{r}: R1 = {list(d['readings'])[0]}, R2 = {list(d['readings'])[1]}, eps = "
                           f"{d['rate_parameter']}" for r, d in runs.items())
        parts.append(f"Legend: {legend}.\n")
        if not smoke_ok and any(d.get("seeds", 16) < 16 for d in runs.values() if name != "so2_sensitivity"):
            parts.append("(fewer than 16 seeds: a smoke or partial run)\n")
    return "\n".join(parts)


def alive_cell(c, d, key):
    """'a/16 (C b, x c) · C 1e-4 · x 2e-3 (tail 1e-2)' for one condition."""
    if "alive" not in c:
        return "-"
    med = c.get("median", {})
    parts = c.get("C_moving"), c.get("sensors_varying")
    envs = d.get("per_env", {}).get(key) if isinstance(d.get("per_env"), dict) else None
    if parts[0] is None and envs:          # older JSON: count the halves from the per-env numbers
        thr = d.get("alive_thresholds", tw.ALIVE)
        cm = sum(1 for e in envs if e.get("C_motion", 0) > thr["C_motion"])
        xs = sum(1 for e in envs if max(e.get("sensor_std", 0), e.get("sensor_std_tail", 0)) > thr["sensor_std"])
        parts = dict(holds=cm), dict(holds=xs)
    split = f" (C {parts[0]['holds']}, x {parts[1]['holds']})" if parts[0] is not None else ""
    tail = f" (tail {med['sensor_std_tail']:.1e})" if "sensor_std_tail" in med else ""
    return (f"{c['alive']['holds']}/{c['alive']['of']}{split} · C {med.get('C_motion', float('nan')):.1e}"
            f" · x {med.get('sensor_std', float('nan')):.1e}{tail}")


def _table(head, rules, rows):
    lines = [f"| {head} | " + " | ".join(rules) + " |", "|---|" + "---|" * len(rules)]
    for key, cells in rows.items():
        lines.append(f"| {key} | " + " | ".join(cells.get(r, "") for r in rules) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = _cli.parser(__doc__, out=None, smoke="accepted for the figure tests (reads what is there)", resumes=False)
    ap.add_argument("--dir", default=_cli.OUT, help="where the figure JSON files are")
    ap.add_argument("--protocol", choices=tw.PROTOCOLS, default="paper")
    args = ap.parse_args(argv)
    text = tables(args.dir, args.protocol, smoke_ok=args.smoke)
    if not text:
        raise SystemExit(f"taichi-so figure claims_table: no figure JSON in '{args.dir}' for the {args.protocol} "
                         f"protocol; run the figure scripts first")
    out_dir = args.out or args.dir
    _cli.write_text(os.path.join(out_dir, "claims_table" + tw.protocol_suffix(args.protocol) + ".md"), text)
    print(text)
    return text


if __name__ == "__main__":
    main()
