#!/usr/bin/python3
"""Plots the loss and MPJPE curves of an mvpose run folder to PNG files.

Reads metrics_steps.csv (loss per logged step) and metrics_epochs.csv (per epoch: losses,
validation MPJPE, ...) and writes loss.png and mpjpe.png beside them (or into --out).
Every column whose name contains "loss" is drawn on the loss plot, every column containing
"mpjpe" on the MPJPE plot; missing files or columns are skipped with a message.

    /usr/bin/python3 scripts/plot_metrics.py runs/h36m_canonical [--out figures/]
"""

import argparse
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)


def read_csv(path):
    """Columns of a CSV as lists of floats (non-numbers become NaN); None when absent."""
    if not os.path.exists(path):
        print(f"{path}: not found, skipped", file=sys.stderr)
        return None
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        print(f"{path}: no rows, skipped", file=sys.stderr)
        return None
    columns = {}
    for name in rows[0].keys():
        values = []
        for row in rows:
            try:
                values.append(float(row[name]))
            except (TypeError, ValueError):
                values.append(math.nan)
        columns[name] = values
    return columns


def plot(series, x_label, y_label, title, path):
    """series: list of (label, xs, ys). Returns True when a file was written."""
    series = [s for s in series if any(math.isfinite(v) for v in s[2])]
    if not series:
        return False
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    for label, xs, ys in series:
        ax.plot(xs, ys, label=label, linewidth=1.2)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    print(f"wrote {path}")
    return True


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="run folder holding metrics_steps.csv / metrics_epochs.csv")
    parser.add_argument("--out", help="folder for the PNG files (default: the run folder)")
    args = parser.parse_args()
    out = args.out or args.run
    os.makedirs(out, exist_ok=True)

    steps = read_csv(os.path.join(args.run, "metrics_steps.csv"))
    epochs = read_csv(os.path.join(args.run, "metrics_epochs.csv"))
    loss_series, mpjpe_series = [], []
    if steps and "step" in steps:
        for name, values in steps.items():
            if "loss" in name:
                loss_series.append((f"{name} (steps)", steps["step"], values))
    if epochs and "step" in epochs:
        for name, values in epochs.items():
            if "loss" in name:
                loss_series.append((f"{name} (epochs)", epochs["step"], values))
            if "mpjpe" in name:
                mpjpe_series.append((name, epochs["step"], values))

    wrote = plot(loss_series, "step", "loss", "Training loss", os.path.join(out, "loss.png"))
    wrote |= plot(mpjpe_series, "step", "MPJPE", "MPJPE", os.path.join(out, "mpjpe.png"))
    if not wrote:
        print(f"{args.run}: no loss or MPJPE values to plot", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
