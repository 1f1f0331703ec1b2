#!/usr/bin/python3
"""Converts learnable-triangulation's Human3.6M labels to mvpose's plain format.

Input: human36m-multiview-labels-GTbboxes.npy, a pickled dict (subject_names, camera_names,
action_names, cameras [subjects x cameras] records with R, t, K, dist, and table: one record per
frame with subject_idx, action_idx, frame_idx, keypoints [17, 3] world mm, bbox_by_camera_tlbr
[cameras, 4]). Output: <out>/labels/ as described in data/README.md. numpy only.

Human3.6M's 2D labels were made with its own distortion formula, not OpenCV's (the tangential
terms differ), so the rig files say dist_model: h36m.

Usage: /usr/bin/python3 scripts/h36m/convert_labels.py LABELS.npy OUT_ROOT
"""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "lib"))
import plain_format  # noqa: E402  the plain format's writer, shared by the converters

# Image sizes of the four Human3.6M cameras (width, height); the labels file does not store them.
IMAGE_SIZES = {
    "54138969": (1000, 1002),
    "55011271": (1000, 1000),
    "58860488": (1000, 1000),
    "60457274": (1000, 1002),
}
DEFAULT_SIZE = (1000, 1000)


def fail(message):
    sys.stderr.write("convert_labels.py: " + message + "\n")
    sys.exit(1)


def rig(camera_names, records):
    return [dict(name=str(name), size=IMAGE_SIZES.get(str(name), DEFAULT_SIZE), K=cam["K"],
                 R=cam["R"], t=cam["t"], dist=cam["dist"])
            for name, cam in zip(camera_names, records)]


def main(argv):
    if len(argv) != 3:
        fail("usage: convert_labels.py LABELS.npy OUT_ROOT")
    src, out = argv[1], argv[2]
    try:
        labels = np.load(src, allow_pickle=True).item()
    except Exception as e:  # any reason the file is not a pickled dict
        fail("%s: cannot read learnable-triangulation labels (%s)" % (src, e))
    for key in ("subject_names", "camera_names", "action_names", "cameras", "table"):
        if key not in labels:
            fail("%s: no '%s' in the labels dict" % (src, key))
    subjects = [str(s) for s in labels["subject_names"]]
    cameras = [str(c) for c in labels["camera_names"]]
    actions = [str(a) for a in labels["action_names"]]
    table = labels["table"]
    records = labels["cameras"]
    if records.shape[:2] != (len(subjects), len(cameras)):
        fail("%s: cameras has shape %s, expected (%d, %d)"
             % (src, records.shape, len(subjects), len(cameras)))
    keypoints = np.asarray(table["keypoints"], dtype=np.float32)
    bboxes = np.asarray(table["bbox_by_camera_tlbr"])
    if keypoints.ndim != 3 or keypoints.shape[1:] != (17, 3):
        fail("%s: table.keypoints has shape %s, expected (F, 17, 3)" % (src, keypoints.shape))
    if bboxes.shape[1:] != (len(cameras), 4):
        fail("%s: table.bbox_by_camera_tlbr has shape %s, expected (F, %d, 4)"
             % (src, bboxes.shape, len(cameras)))
    if not np.isfinite(keypoints).all():
        bad = int(np.nonzero(~np.isfinite(keypoints).reshape(len(keypoints), -1).all(1))[0][0])
        fail("%s: table row %d has non-finite keypoints" % (src, bad))

    labels_dir = plain_format.write_labels(
        out, subjects, cameras, actions, [rig(cameras, records[s]) for s in range(len(subjects))],
        dict(subject_idx=table["subject_idx"], action_idx=table["action_idx"],
             frame_idx=table["frame_idx"], joints_3d=keypoints, bboxes=bboxes),
        extra_meta="source: " + os.path.basename(src) + "\n")
    print("wrote %d frames, %d subjects, %d cameras, %d actions to %s"
          % (len(table), len(subjects), len(cameras), len(actions), labels_dir))


if __name__ == "__main__":
    main(sys.argv)
