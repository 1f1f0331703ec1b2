#!/usr/bin/python3
"""Learning curves of several mvpose runs: validation 3D-MPJPE against training wall-clock time.

Reads each run folder's metrics_epochs.csv (a row per validation pass: `seconds` since the run
started, `val_mpjpe`, `val_mpjpe_2d`, `train_mpjpe`, ...) and writes one figure with a curve per
run and a markdown table (last and best validation error, the training-subset error beside it,
steps and time).

    /usr/bin/python3 scripts/plot_learning_curves.py --png curves.png --table table.md \\
        [--training] [--rows] name1=run_folder1 name2=run_folder2 ...

--training also draws each run's training-subset error (dashed, same colour), so that underfitting
and overfitting can be told apart; --rows adds a table of every validation pass under the summary.
"""

import argparse
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)


def number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def read_run(folder):
    """The validation rows of a run: dicts of floats (the stage's name kept as text), in order; []
    when there are none."""
    path = os.path.join(folder, "metrics_epochs.csv")
    if not os.path.exists(path):
        print(f"{path}: not found, skipped", file=sys.stderr)
        return []
    with open(path, newline="") as f:
        rows = [{k: v if k == "stage" else number(v) for k, v in row.items()}
                for row in csv.DictReader(f)]
    return [r for r in rows if math.isfinite(r.get("val_mpjpe", math.nan))]


def fmt(value, digits=1):
    return f"{value:.{digits}f}" if math.isfinite(value) else "-"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="NAME=RUN_FOLDER")
    parser.add_argument("--png", required=True, help="figure to write")
    parser.add_argument("--table", help="markdown table to write (default: standard output)")
    parser.add_argument("--title", default="Validation 3D-MPJPE against training time")
    parser.add_argument("--training", action="store_true",
                        help="also draw the training-subset 3D-MPJPE of each run (dashed)")
    parser.add_argument("--rows", action="store_true",
                        help="add a table of every validation pass of each run")
    args = parser.parse_args()

    runs = []
    for item in args.runs:
        name, sep, folder = item.partition("=")
        if not sep:
            parser.error(f"'{item}' is not NAME=RUN_FOLDER")
        rows = read_run(folder)
        if rows:
            runs.append((name, rows))
    if not runs:
        print("no run has a validation row to plot", file=sys.stderr)
        return 1

    fig, ax = plt.subplots(figsize=(8, 5), dpi=110)
    for name, rows in runs:
        minutes = [r["seconds"] / 60 for r in rows]
        (line,) = ax.plot(minutes, [r["val_mpjpe"] for r in rows], marker="o", markersize=3,
                          linewidth=1.3, label=f"{name}, validation" if args.training else name)
        trained = [(m, r.get("train_mpjpe", math.nan)) for m, r in zip(minutes, rows)]
        trained = [(m, v) for m, v in trained if math.isfinite(v)]
        if args.training and trained:
            ax.plot(*zip(*trained), linestyle="--", linewidth=1.1, color=line.get_color(),
                    label=f"{name}, training subset")
    ax.set_xlabel("training wall-clock time (min, validation passes included)")
    ax.set_ylabel("3D-MPJPE (mm)" if args.training else "validation 3D-MPJPE (mm)")
    ax.set_yscale("log")
    ax.set_title(args.title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(args.png)), exist_ok=True)
    fig.savefig(args.png)
    plt.close(fig)
    print(f"wrote {args.png}", file=sys.stderr)

    lines = ["| run | steps | time (min) | val 3D (mm), last | val 3D, best | val 2D (px), last "
             "| training subset 3D (mm), last |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for name, rows in runs:
        last = rows[-1]
        best = min(r["val_mpjpe"] for r in rows)
        lines.append(f"| {name} | {int(last['step'])} | {fmt(last['seconds'] / 60)} | "
                     f"{fmt(last['val_mpjpe'])} | {fmt(best)} | "
                     f"{fmt(last.get('val_mpjpe_2d', math.nan), 2)} | "
                     f"{fmt(last.get('train_mpjpe', math.nan))} |")
    if args.rows:
        for name, rows in runs:
            lines += ["", f"Every validation pass of {name}:", "",
                      "| epoch | stage | step | time (min) | val 3D (mm) | val 2D (px) "
                      "| training subset 3D (mm) |",
                      "|---:|---|---:|---:|---:|---:|---:|"]
            for r in rows:
                lines.append(f"| {fmt(r.get('epoch', math.nan), 0)} | {r.get('stage', '')} | "
                             f"{fmt(r['step'], 0)} | "
                             f"{fmt(r['seconds'] / 60)} | {fmt(r['val_mpjpe'])} | "
                             f"{fmt(r.get('val_mpjpe_2d', math.nan), 2)} | "
                             f"{fmt(r.get('train_mpjpe', math.nan))} |")
    table = "\n".join(lines) + "\n"
    if args.table:
        with open(args.table + ".tmp", "w") as f:
            f.write(table)
        os.replace(args.table + ".tmp", args.table)
    else:
        sys.stdout.write(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
