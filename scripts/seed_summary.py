#!/usr/bin/env python3
"""Markdown tables of methods trained with several seeds, from `mvpose eval --json` files.

    seed_summary.py [--layout actions|splits|none]... [--train METHOD=F1,F2,...]...
                    [--paired METHOD,METHOD,...]... [--only-paired] METHOD=F1,F2,... ...

Each METHOD=... names one file per seed. Per method: the mean over seeds of the 3D-MPJPE with
their standard deviation and its share of the mean, a 95% bootstrap interval for the mean that
resamples the test sequences (subject x action: frames of one sequence are not independent, so
they are resampled together), the root-relative and 2D errors and, with --train, the
training-set error; then the errors per action and/or per split (seen / unseen subjects), one
table per --layout (default: actions); then where each method's seed spread comes from (seeds
that differ sequence by sequence, which a larger test set averages out, against seeds that
differ on every sequence alike); then every pair of methods: the difference of their means,
whether it exceeds the seed spread (a two-sided t-test at 5%), and a paired bootstrap interval
over the sequences.
The t-test is Welch's for methods trained apart. Methods named together in one --paired share
their training up to a fork with each seed (the second stages forked from one first-stage
checkpoint per seed): their seeds are not independent, so they are compared by the paired test
on the per-seed differences, seed i of one against seed i of the other. --only-paired lists
the differences of paired methods alone (a model against its own continuation, say; without
--paired, none: for rows that are neither independent nor paired).
Uses only the standard library and numpy.
"""
import argparse
import json
import math
import statistics
import sys

import numpy as np

BOOTSTRAP_DRAWS = 10000


def fail(message):
    print(f"seed_summary.py: {message}", file=sys.stderr)
    sys.exit(2)


def read_result(path):
    try:
        with open(path) as f:
            results = json.load(f)["results"]
    except (OSError, ValueError, KeyError) as e:
        fail(f"{path}: not an `mvpose eval --json` file ({e})")
    if len(results) != 1:
        fail(f"{path}: holds {len(results)} results, expected one")
    return results[0]


def group_arg(text):
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"'{text}': expected METHOD=FILE,FILE,...")
    name, files = text.split("=", 1)
    paths = [p for p in files.split(",") if p]
    if not name or not paths:
        raise argparse.ArgumentTypeError(f"'{text}': expected METHOD=FILE,FILE,...")
    return name, paths


def mean_of(result, metric, path):
    value = result["metrics"][metric]["overall"]["mean"]
    if value is None or not math.isfinite(value):
        fail(f"{path}: {metric} has no finite mean")
    return value


def regularized_incomplete_beta(x, a, b):
    """I_x(a, b) by the continued fraction of its series (modified Lentz), on the side of
    x = a / (a + b) where it converges fast."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    if x > (a + 1.0) / (a + b + 2.0):
        return 1.0 - regularized_incomplete_beta(1.0 - x, b, a)
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) +
                     a * math.log(x) + b * math.log1p(-x)) / a
    tiny = 1e-300
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (d if abs(d) > tiny else tiny)
    fraction = d
    for m in range(1, 500):
        for numerator in (m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m)),
                          -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1))):
            d = 1.0 + numerator * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + numerator / c
            c = c if abs(c) > tiny else tiny
            fraction *= c * d
        if abs(c * d - 1.0) < 1e-15:
            break
    return front * fraction


def student_t_critical(degrees, level=0.975):
    """The `level` quantile of Student's t with `degrees` (not necessarily whole) degrees of
    freedom, by bisection on its distribution function 1 - I_{v/(v+t^2)}(v/2, 1/2) / 2."""
    def upper_tail(t):
        return 0.5 * regularized_incomplete_beta(degrees / (degrees + t * t), degrees / 2.0, 0.5)
    lo, hi = 0.0, 1.0
    while upper_tail(hi) > 1.0 - level:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if upper_tail(mid) > 1.0 - level else (lo, mid)
    return 0.5 * (lo + hi)


def welch_bound(a, b):
    """Half-width of the 95% interval of mean(b) - mean(a) for independent seeds (Welch)."""
    va, vb = statistics.variance(a) / len(a), statistics.variance(b) / len(b)
    if va + vb == 0.0:
        return 0.0, float("inf")
    degrees = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1))
    return student_t_critical(degrees) * math.sqrt(va + vb), degrees


def paired_bound(a, b):
    """Half-width of the 95% interval of mean(b - a) over seeds paired by position."""
    differences = [y - x for x, y in zip(a, b)]
    return (student_t_critical(len(differences) - 1) * statistics.stdev(differences) /
            math.sqrt(len(differences)), len(differences) - 1)


def spread(values):
    mean = statistics.mean(values)
    std = statistics.stdev(values) if len(values) > 1 else float("nan")
    return mean, std


def plus_minus(values, decimals=1):
    mean, std = spread(values)
    if math.isnan(std):
        return f"{mean:.{decimals}f}"
    return f"{mean:.{decimals}f} ± {std:.{decimals}f}"


class Method:
    def __init__(self, name, paths):
        self.name = name
        self.paths = paths
        self.results = [read_result(p) for p in paths]
        self.mpjpe = [mean_of(r, "mpjpe", p) for r, p in zip(self.results, paths)]
        self.root_relative = [mean_of(r, "mpjpe_root_relative", p)
                              for r, p in zip(self.results, paths)]
        self.mpjpe_2d = [r["metrics"]["mpjpe_2d"]["overall"]["mean"] for r in self.results]
        self.train = None
        # Per sequence: the mean over seeds of its error, and its frame count.
        sequences = None
        for r, p in zip(self.results, paths):
            per_sequence = r["metrics"]["mpjpe"].get("per_sequence")
            if not per_sequence:
                fail(f"{p}: no per_sequence breakdown (written by an older mvpose eval)")
            keys = {k for k, s in per_sequence.items() if s["count"] > 0}
            sequences = keys if sequences is None else sequences & keys
        self.sequences = sorted(sequences)
        # Seeds x sequences.
        self.seed_sequence_error = np.array([
            [r["metrics"]["mpjpe"]["per_sequence"][q]["mean"] for q in self.sequences]
            for r in self.results])
        self.sequence_error = self.seed_sequence_error.mean(axis=0)
        self.sequence_count = np.array([
            self.results[0]["metrics"]["mpjpe"]["per_sequence"][q]["count"]
            for q in self.sequences], dtype=float)


def bootstrap_interval(errors, counts, draws):
    """95% percentile interval of the count-weighted mean when the sequences are resampled."""
    means = (errors[draws] * counts[draws]).sum(axis=1) / counts[draws].sum(axis=1)
    return np.percentile(means, 2.5), np.percentile(means, 97.5)


def draws_for(n):
    return np.random.default_rng(0).integers(0, n, size=(BOOTSTRAP_DRAWS, n))


def seed_variance_parts(errors, counts):
    """Splits the variance over seeds of the count-weighted mean error into two parts, under the
    model e[s, q] = mu_q + a_s + g_sq (seed effect a, seed-by-sequence effect g, independent).
    The mean of seed s is m_s = sum_q w_q e[s, q] with w = counts / counts.sum(), so
    Var(m_s) = var(a) + var(g) sum_q w_q^2: the second part shrinks as the test set grows.
    var(g) is estimated from the residuals r = e - mean_s e - (m_s - mean_s m_s), whose sum of
    squares has expectation var(g) (S - 1)(Q - 2 + Q sum_q w_q^2).
    Returns (Var(m_s) over seeds with ddof 1, its part from g), or None when there is too little
    to tell them apart (one seed, or a single sequence)."""
    seeds, sequences = errors.shape
    if seeds < 2 or sequences < 2:
        return None
    w = counts / counts.sum()
    seed_means = errors @ w
    residual = errors - errors.mean(axis=0) - (seed_means - seed_means.mean())[:, None]
    degrees = (seeds - 1) * (sequences - 2 + sequences * (w ** 2).sum())
    per_sequence_part = (residual ** 2).sum() / degrees * (w ** 2).sum()
    return float(np.var(seed_means, ddof=1)), float(per_sequence_part)


def spread_sources(methods):
    lines = []
    counts = set()
    for m in methods:
        parts = seed_variance_parts(m.seed_sequence_error, m.sequence_count)
        if parts is None:
            continue
        counts.add(len(m.sequences))
        total, per_sequence = parts
        if total <= 0.0:
            lines.append(f"- {m.name}: no spread between the seeds' means")
            continue
        if per_sequence >= total:
            # Both parts are estimates: with few seeds the per-sequence one can exceed the whole.
            lines.append(f"- {m.name}: all of the seed variance ({math.sqrt(total):.1f} mm std) "
                         "is seeds differing sequence by sequence (that part is estimated at "
                         f"{100.0 * per_sequence / total:.0f}% of it); nothing is left to seeds "
                         "differing on every sequence alike")
            continue
        lines.append(f"- {m.name}: {100.0 * per_sequence / total:.0f}% of the seed variance "
                     f"({math.sqrt(total):.1f} mm std) is seeds differing sequence by sequence; "
                     f"seeds differing on every sequence alike leave "
                     f"{math.sqrt(total - per_sequence):.1f} mm std")
    if not lines:
        return
    print()
    tested = (f"{counts.pop()} test sequences" if len(counts) == 1 else
              "methods tested on " + ", ".join(str(c) for c in sorted(counts)) + " sequences")
    print(f"Where the seed spread comes from ({tested}): the part from seeds that differ sequence "
          "by sequence falls as the test set grows; the rest does not:")
    print()
    print("\n".join(lines))


def breakdown_table(methods, group):
    """3D-MPJPE per action or per split, mean ± std over seeds, one row per method."""
    columns = sorted({k for m in methods for r in m.results for k in r["metrics"]["mpjpe"][group]})
    if not columns:
        return
    print()
    print(f"3D-MPJPE (mm) {'per action' if group == 'per_action' else 'per split'}, mean ± "
          "std over seeds:")
    print()
    print("| method | " + " | ".join(columns) + " |")
    print("|---|" + "---:|" * len(columns))
    for m in methods:
        cells = []
        for c in columns:
            values = [r["metrics"]["mpjpe"][group].get(c, {}).get("mean") for r in m.results]
            cells.append("-" if any(v is None for v in values) else plus_minus(values))
        print(f"| {m.name} | " + " | ".join(cells) + " |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--layout", choices=["actions", "splits", "none"], action="append",
                        help="a breakdown table: per action or per split (repeatable), or none")
    parser.add_argument("--train", type=group_arg, action="append", default=[],
                        help="METHOD=FILES of the training-set evaluation")
    parser.add_argument("--paired", action="append", default=[],
                        help="METHOD,METHOD,...: methods forked from one training per seed, "
                        "compared seed by seed (repeatable)")
    parser.add_argument("--only-paired", action="store_true",
                        help="list the differences of paired methods only")
    parser.add_argument("methods", type=group_arg, nargs="+")
    args = parser.parse_args()

    methods = [Method(name, paths) for name, paths in args.methods]
    for name, paths in args.train:
        match = [m for m in methods if m.name == name]
        if not match:
            fail(f"--train {name}: no such method among {[m.name for m in methods]}")
        match[0].train = [mean_of(read_result(p), "mpjpe", p) for p in paths]
    # Pairs of method names whose seeds are paired; names not among the methods are ignored, so
    # one --paired can name every fork an experiment may hold.
    paired = set()
    for group in args.paired:
        names = [n for n in group.split(",") if n]
        present = [m for m in methods if m.name in names]
        for a in present:
            for b in present:
                if a is not b and len(a.mpjpe) != len(b.mpjpe):
                    fail(f"--paired {group}: {a.name} has {len(a.mpjpe)} seeds and {b.name} "
                         f"{len(b.mpjpe)}; paired seeds need as many of each")
                paired.add((a.name, b.name))

    print("| method | seeds | 3D-MPJPE (mm) | seed std / mean | 95% interval (sequences) "
          "| root-relative (mm) | 2D-MPJPE (px) | training set (mm) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for m in methods:
        mean, std = spread(m.mpjpe)
        lo, hi = bootstrap_interval(m.sequence_error, m.sequence_count, draws_for(len(m.sequences)))
        share = "-" if math.isnan(std) else f"{100.0 * std / mean:.1f}%"
        train = plus_minus(m.train) if m.train else "-"
        print(f"| {m.name} | {len(m.mpjpe)} | {plus_minus(m.mpjpe)} | {share} | "
              f"{lo:.1f}-{hi:.1f} | {plus_minus(m.root_relative)} | "
              f"{plus_minus(m.mpjpe_2d, 2)} | {train} |")

    spread_sources(methods)

    for layout in args.layout or ["actions"]:
        if layout != "none":
            breakdown_table(methods, "per_action" if layout == "actions" else "per_split")

    pairs = [(a, b) for i, a in enumerate(methods) for b in methods[i + 1:]
             if not args.only_paired or (a.name, b.name) in paired]
    if pairs:
        print()
        print("Differences (second minus first, mm). Exceeds the seed spread when |d| is over "
              "the bound, the half-width of its 95% t interval over seeds (Welch's for methods "
              "trained apart; paired seed by seed for methods forked from one training per "
              "seed); the interval after it resamples the test sequences, paired:")
        print()
        for a, b in pairs:
            mean_a, std_a = spread(a.mpjpe)
            mean_b, std_b = spread(b.mpjpe)
            d = mean_b - mean_a
            shared = sorted(set(a.sequences) & set(b.sequences))
            ia = [a.sequences.index(q) for q in shared]
            ib = [b.sequences.index(q) for q in shared]
            lo, hi = bootstrap_interval(b.sequence_error[ib] - a.sequence_error[ia],
                                        a.sequence_count[ia], draws_for(len(shared)))
            if math.isnan(std_a) or math.isnan(std_b):
                verdict = "one seed: no spread to compare with"
            else:
                is_paired = (a.name, b.name) in paired
                bound, degrees = (paired_bound if is_paired else welch_bound)(a.mpjpe, b.mpjpe)
                test = (f"{'paired' if is_paired else 'Welch'}, {degrees:.1f} degrees of "
                        "freedom" if math.isfinite(degrees) else "no spread in either")
                verdict = (f"**exceeds** the seed spread (bound {bound:.1f}, {test})"
                           if abs(d) > bound else
                           f"within the seed spread (bound {bound:.1f}, {test})")
            print(f"- {b.name} − {a.name}: {d:+.1f} mm ({100.0 * d / mean_a:+.1f}%), "
                  f"{verdict}; sequences {lo:+.1f} to {hi:+.1f}")


if __name__ == "__main__":
    main()
