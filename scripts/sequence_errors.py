#!/usr/bin/env python3
"""How the 3D error of an `mvpose eval --json` file spreads over its sequences: the mean, the
median, the worst sequences, and the mean without them (how much a few hard sequences weigh).

    /usr/bin/python3 scripts/sequence_errors.py demo/eval.json [--worst 2] [--metric mpjpe]
"""
import argparse
import json
import statistics
import sys


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("json", help="the file `mvpose eval --json` wrote")
    parser.add_argument("--worst", type=int, default=2, help="worst sequences to list (default 2)")
    parser.add_argument("--metric", default="mpjpe",
                        help="mpjpe | mpjpe_root_relative | mpjpe_2d (default mpjpe)")
    args = parser.parse_args()
    try:
        results = json.load(open(args.json))["results"]
    except (OSError, ValueError, KeyError) as e:
        sys.exit(f"sequence_errors.py: {args.json}: not an `mvpose eval --json` file ({e})")
    for result in results:
        sequences = {name: stat["mean"] for name, stat in
                     result["metrics"][args.metric]["per_sequence"].items()
                     if stat["mean"] is not None}
        if not sequences:
            sys.exit(f"sequence_errors.py: {args.json}: '{result['name']}' has no sequences")
        values = sorted(sequences.values())
        worst = sorted(sequences.items(), key=lambda item: -item[1])[:args.worst]
        rest = values[:len(values) - len(worst)]
        print(f"{result['name']}: {len(values)} sequences, mean {statistics.mean(values):.1f}, "
              f"median {statistics.median(values):.1f}; worst: " +
              ", ".join(f"{name} {value:.1f}" for name, value in worst) +
              (f"; mean without them {statistics.mean(rest):.1f}" if rest else ""))


if __name__ == "__main__":
    main()
