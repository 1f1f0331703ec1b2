#!/usr/bin/env python3
"""How near the person comes to a camera, and how often a box touches the image edge, in a dataset
of mvpose's plain format (what `mvpose synth` writes): for the training subjects as a whole and for
each test sequence, to tell whether a hard test sequence is unusual in these respects.

    /usr/bin/python3 scripts/sequence_conditions.py data/small [--sequence S16/Waving-1]

Depth is the median camera-frame z of the sequence's 3D joints in its nearest camera; a box
touches the edge when it reaches row or column 0 or the last one.
"""
import argparse
import os
import sys

import numpy as np
import yaml


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", help="dataset folder (labels/ and processed/)")
    parser.add_argument("--sequence", action="append", default=[],
                        help="SUBJECT/ACTION to report on its own (repeatable)")
    args = parser.parse_args()
    labels = os.path.join(args.root, "labels")
    meta = yaml.safe_load(open(os.path.join(labels, "meta.yaml")))
    subjects, actions = meta["subject_names"], meta["action_names"]
    cameras = meta["camera_names"]
    joints = np.load(os.path.join(labels, "joints_3d.npy"))
    boxes = np.load(os.path.join(labels, "bboxes.npy"))  # [F, C, 4] top, left, bottom, right
    subject_of = np.load(os.path.join(labels, "subject_idx.npy"))
    action_of = np.load(os.path.join(labels, "action_idx.npy"))
    train = set(meta["train_subjects"])
    rigs = {}

    def rig(subject):
        if subject not in rigs:
            path = os.path.join(labels, "cameras", subject + ".yaml")
            rigs[subject] = {c["name"]: c for c in yaml.safe_load(open(path))["cameras"]}
        return rigs[subject]

    def conditions(s, a):
        rows = (subject_of == s) & (action_of == a)
        if not rows.any():
            return None
        cams = rig(subjects[s])
        depth = min(np.median(joints[rows] @ np.array(cams[c]["R"]).T + np.array(cams[c]["t"]),
                              axis=(0, 1))[2] for c in cameras)
        at_edge = np.zeros(rows.sum(), dtype=bool)
        for ci, c in enumerate(cameras):
            width, height = cams[c]["image_size"]
            b = boxes[rows, ci]
            present = b.any(axis=1)
            at_edge |= present & ((b[:, 0] <= 0) | (b[:, 1] <= 0) | (b[:, 2] >= height - 1) |
                                  (b[:, 3] >= width - 1))
        return depth, at_edge

    train_depths, train_edges = [], []
    for s, name in enumerate(subjects):
        if name not in train:
            continue
        for a in range(len(actions)):
            found = conditions(s, a)
            if found:
                train_depths.append(found[0])
                train_edges.append(found[1])
    if not train_depths:
        sys.exit("no training sequences in " + labels)
    depths = np.array(train_depths)
    edges = np.concatenate(train_edges)
    print(f"training: {len(depths)} sequences; nearest-camera depth percentiles 1/5/50: "
          f"{np.percentile(depths, 1):.0f} / {np.percentile(depths, 5):.0f} / "
          f"{np.percentile(depths, 50):.0f} mm; sequences with a camera nearer than 3 m: "
          f"{(depths < 3000).mean():.1%}; frames with a box at an image edge: {edges.mean():.1%}")
    for item in args.sequence:
        subject, action = item.split("/")
        found = conditions(subjects.index(subject), actions.index(action))
        depth, at_edge = found
        print(f"{item}: nearest-camera depth {depth:.0f} mm ({(depths < depth).mean():.1%} of "
              f"training sequences come nearer); frames with a box at an image edge: "
              f"{at_edge.mean():.0%}")


if __name__ == "__main__":
    main()
