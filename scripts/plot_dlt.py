#!/usr/bin/python3
"""Draws the CSVs of `mvpose bench dlt` as the paper's Figure 3.

    /usr/bin/python3 scripts/plot_dlt.py [FOLDER] [--out FILE]

FOLDER holds singular_values.csv, accuracy.csv and timing.csv (default experiments/dlt); the
figure goes to FOLDER/figure3.png unless --out says otherwise. Panels: (a) E[sigma_min(A*)]
against 2D noise with its least-squares line (Theorem 1), (b) 3D error of DLT-SII with T = 1, 2, 3
and of SVD-based DLT, (c) time per call against batch size on CPU, (d) the same on CUDA when the
benchmark ran there.
"""
import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(folder, name, columns):
    path = os.path.join(folder, name)
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        sys.exit(f"plot_dlt: cannot read {path}: {e.strerror} "
                 f"(run `mvpose bench dlt --out {folder}` first)")
    missing = [c for c in columns if rows and c not in rows[0]]
    if not rows or missing:
        sys.exit(f"plot_dlt: {path} is empty or lacks columns {missing}")
    return rows


def column(rows, name, cast=float):
    return [cast(r[name]) for r in rows]


def timing_panel(ax, rows, device):
    rows = sorted((r for r in rows if r["device"] == device), key=lambda r: int(r["batch"]))
    batch = column(rows, "batch", int)
    fused = device == "cpu"
    styles = [("svd_forward_s", "SVD forward", "C0", "-"),
              ("sii_forward_s", "SII fused forward" if fused else "SII forward", "C3", "-"),
              ("svd_forward_backward_s", "SVD forward+backward", "C0", "--"),
              ("sii_forward_backward_s",
               "SII fused forward+backward" if fused else "SII forward+backward", "C3", "--")]
    if fused and "sii_composite_forward_s" in rows[0]:
        styles += [("sii_composite_forward_s", "SII tensor ops forward", "C1", "-"),
                   ("sii_composite_forward_backward_s", "SII tensor ops forward+backward", "C1",
                    "--"),
                   ("floor_forward_backward_s", "arithmetic floor, forward+backward", "0.5",
                    ":")]
    for key, label, colour, line in styles:
        ax.loglog(batch, column(rows, key), line, color=colour, marker="o", ms=3, label=label)
    last = rows[-1]
    ax.set_title(f"{'c' if device == 'cpu' else 'd'}) {device.upper()} profiling "
                 f"(SVD/SII at {int(last['batch']):,}: {float(last['forward_ratio']):.0f}x)")
    ax.set_xlabel("batch size (points, 4 views)")
    ax.set_ylabel("time (s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", nargs="?", default="experiments/dlt")
    parser.add_argument("--out", help="PNG to write (default FOLDER/figure3.png)")
    args = parser.parse_args()

    sigma = read(args.folder, "singular_values.csv", ["noise_px", "sigma_min_mean", "fit"])
    accuracy = read(args.folder, "accuracy.csv",
                    ["noise_px", "svd_mm", "sii_t1_mm", "sii_t2_mm", "sii_t3_mm"])
    timing = read(args.folder, "timing.csv",
                  ["device", "batch", "svd_forward_s", "sii_forward_s", "forward_ratio",
                   "svd_forward_backward_s", "sii_forward_backward_s"])
    devices = [d for d in ("cpu", "cuda") if any(r["device"] == d for r in timing)]

    fig, axes = plt.subplots(1, 2 + len(devices), figsize=(4.2 * (2 + len(devices)), 3.6))
    noise = column(sigma, "noise_px")
    ax = axes[0]
    ax.plot(noise, column(sigma, "sigma_min_mean"), "o", color="C0", ms=4, label="measured")
    ax.plot(noise, column(sigma, "fit"), "-", color="C1", label="least-squares line")
    ax.set_title("a) Theorem 1")
    ax.set_xlabel("2D noise (px, std)")
    ax.set_ylabel(r"$\mathbb{E}[\sigma_{min}(A^*)]$")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)

    ax = axes[1]
    noise = column(accuracy, "noise_px")
    ax.plot(noise, column(accuracy, "svd_mm"), "-", color="k", lw=2.5, alpha=0.4, label="SVD")
    for t, colour in zip((1, 2, 3), ("C2", "C3", "C4")):
        ax.plot(noise, column(accuracy, f"sii_t{t}_mm"), "--", color=colour, label=f"SII, T={t}")
    ax.set_title("b) Accuracy")
    ax.set_xlabel("2D noise (px, std)")
    ax.set_ylabel("3D-MPJPE (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)

    for ax, device in zip(axes[2:], devices):
        timing_panel(ax, timing, device)

    fig.tight_layout()
    out = args.out or os.path.join(args.folder, "figure3.png")
    tmp = out + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
