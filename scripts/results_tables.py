#!/usr/bin/python3
"""Markdown tables from `mvpose eval --json` files, one row per method (the paper's Tables 1-3).

    results_tables.py --layout actions --metric mpjpe a.json b.json ...

Layouts: actions (one column per action, then Mean), split_actions (actions of seen subjects,
then of unseen ones, then Mean), splits (seen, unseen, Mean), cameras (2D error per camera).
Cells are means over samples; a group whose errors were partly non-finite is marked with *.
Reads the JSON with python3's json module only.
"""

import argparse
import json
import sys


def load(paths):
    methods = []
    for path in paths:
        try:
            with open(path) as f:
                methods.extend(json.load(f)["results"])
        except (OSError, ValueError, KeyError) as e:
            sys.exit(f"{path}: not an mvpose eval JSON file ({e})")
    return methods


def cell(stat):
    if stat is None or stat.get("count", 0) == 0 or stat.get("mean") is None:
        return "-"
    text = f"{stat['mean']:.1f}"
    return text + ("*" if stat.get("non_finite", 0) else "")


def table(methods, layout, metric):
    columns = []  # (title, getter)
    breakdowns = [m["metrics"][metric] for m in methods]
    if layout == "actions":
        actions = sorted({a for b in breakdowns for a in b["per_action"]})
        columns = [(a, lambda b, a=a: b["per_action"].get(a)) for a in actions]
    elif layout == "cameras":
        cameras = sorted({c for b in breakdowns for c in b["per_camera"]})
        columns = [(c, lambda b, c=c: b["per_camera"].get(c)) for c in cameras]
    elif layout == "splits":
        columns = [(s, lambda b, s=s: b["per_split"].get(s)) for s in ("seen", "unseen")]
    elif layout == "split_actions":
        for split in ("seen", "unseen"):
            actions = sorted({a for b in breakdowns for a in b["per_split_action"].get(split, {})})
            columns += [(f"{a} ({split})", lambda b, s=split, a=a:
                         b["per_split_action"].get(s, {}).get(a)) for a in actions]
    else:
        sys.exit(f"unknown layout {layout}")
    columns.append(("Mean", lambda b: b["overall"]))
    lines = ["| method | " + " | ".join(t for t, _ in columns) + " |",
             "|---|" + "---|" * len(columns)]
    for method, b in zip(methods, breakdowns):
        lines.append(f"| {method['name']} | " + " | ".join(cell(g(b)) for _, g in columns) + " |")
    if any(s.get("non_finite", 0) for b in breakdowns for s in [b["overall"]]):
        lines.append("\n\\* some predictions were non-finite (failed triangulations) and are "
                     "left out of the mean")
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+")
    parser.add_argument("--layout", default="actions",
                        choices=["actions", "split_actions", "splits", "cameras"])
    parser.add_argument("--metric", default="mpjpe",
                        choices=["mpjpe", "mpjpe_root_relative", "mpjpe_2d"])
    args = parser.parse_args()
    sys.stdout.write(table(load(args.files), args.layout, args.metric))


if __name__ == "__main__":
    main()
