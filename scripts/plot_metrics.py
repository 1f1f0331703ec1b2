#!/usr/bin/python3
"""Plots the loss, MPJPE and diagnostic curves of an mvpose run folder to PNG files.

Reads metrics_steps.csv (per logged step) and metrics_epochs.csv (per validation pass) and writes
beside them (or into --out):
  loss.png         every column whose name contains "loss"
  mpjpe.png        3D-MPJPE columns (mm): validation and training subset
  mpjpe_2d.png     2D-MPJPE columns (crop pixels)
  grad_norms.png   gradient norm per module group (grad_norm_<group>)
  spread.png       per joint: spread of the predictions across samples / spread of the targets,
                   training batches and validation passes (near 0: the joint has collapsed)
  confidence.png   per joint: mean largest heatmap probability (near 1: one-hot heatmaps)
Missing files or columns are skipped with a message.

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


def plot(series, x_label, y_label, title, path, log_y=False):
    """series: list of (label, xs, ys). Returns True when a file was written."""
    series = [s for s in series if any(math.isfinite(v) for v in s[2])]
    if not series:
        return False
    fig, ax = plt.subplots(figsize=(8, 4.5) if len(series) > 8 else (7, 4), dpi=100)
    for label, xs, ys in series:
        ax.plot(xs, ys, label=label, linewidth=1.2)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.set_title(title)
    if log_y:
        ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small" if len(series) > 8 else "medium",
              ncol=2 if len(series) > 8 else 1)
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
    loss_series, mpjpe_series, mpjpe_2d_series, grad_series = [], [], [], []
    spread_series, confidence_series = [], []
    if steps and "step" in steps:
        for name, values in steps.items():
            if "loss" in name:
                loss_series.append((f"{name} (steps)", steps["step"], values))
            if name.startswith("grad_norm_"):
                grad_series.append((name[len("grad_norm_"):], steps["step"], values))
            if name.startswith("spread_ratio_") and name != "spread_ratio_min":
                spread_series.append((f"train {name[len('spread_ratio_'):]}", steps["step"], values))
            if name.startswith("confidence_"):
                confidence_series.append(
                    (f"train {name[len('confidence_'):]}", steps["step"], values))
    if epochs and "step" in epochs:
        for name, values in epochs.items():
            if "loss" in name:
                loss_series.append((f"{name} (epochs)", epochs["step"], values))
            if "mpjpe_2d" in name:
                mpjpe_2d_series.append((name, epochs["step"], values))
            elif "mpjpe" in name:
                mpjpe_series.append((name, epochs["step"], values))
            if name.startswith("val_spread_ratio_") and name != "val_spread_ratio_min":
                spread_series.append((f"val {name[len('val_spread_ratio_'):]}", epochs["step"], values))
            if name.startswith("val_confidence_"):
                confidence_series.append(
                    (f"val {name[len('val_confidence_'):]}", epochs["step"], values))

    wrote = plot(loss_series, "step", "loss", "Training loss", os.path.join(out, "loss.png"))
    wrote |= plot(mpjpe_series, "step", "3D-MPJPE (mm)", "3D-MPJPE", os.path.join(out, "mpjpe.png"))
    wrote |= plot(mpjpe_2d_series, "step", "2D-MPJPE (crop px)", "2D-MPJPE",
                  os.path.join(out, "mpjpe_2d.png"))
    wrote |= plot(grad_series, "step", "gradient L2 norm", "Gradient norm per module group",
                  os.path.join(out, "grad_norms.png"), log_y=True)
    wrote |= plot(spread_series, "step", "prediction spread / target spread",
                  "Per-joint spread across samples (0: collapsed)", os.path.join(out, "spread.png"))
    wrote |= plot(confidence_series, "step", "mean largest heatmap probability",
                  "Per-joint heatmap confidence", os.path.join(out, "confidence.png"))
    if not wrote:
        print(f"{args.run}: no loss or MPJPE values to plot", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
