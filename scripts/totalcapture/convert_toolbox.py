#!/usr/bin/python3
"""Converts the TotalCapture-Toolbox layout into mvpose's plain dataset format (data/README.md).

The TotalCapture-Toolbox (the extraction most users of Qiu et al.'s and Remelli et al.'s
TotalCapture code ran) leaves
  <images>/s_01_act_02_subact_02_ca_01/000000.jpg      frames, 0-based, per subject x action x
                                                       subaction x camera (1-based camera id)
  <annot>/totalcapture_train.pkl, totalcapture_validation.pkl
a pickled list of one dict per image: image (relative to <images>), subject (int), action (int:
1 rom, 2 walking, 3 acting, 4 running, 5 freestyle), subaction, image_id (frame, 0-based),
camera_id (0-based), camera (R: cam_from_world; T: the camera centre in world millimetres; fx,
fy, cx, cy; k [3x1], p [2x1]: TotalCapture's one radial coefficient as k[0]), joints_gt
[16, 3] world millimetres in the toolbox's joint order, joints_2d [16, 2], box (two corners).

This converter writes labels/ in the plain format with the totalcapture16 joint set, the names
mvpose's raw TotalCapture reader uses (subjects s1..s5, sequences walking2, cameras 1..8), so
configs/train/totalcapture_paper.yaml works with data.format: plain; frames are linked one
folder per sequence and camera (processed/<subject>/<sequence>/imageSequence/<camera> ->
<images>/s_.._ca_..; meta.yaml names the toolbox's file pattern) or copied with --copy. Before
writing anything it checks that every frame's world joints agree between its cameras, and that
they project through the converted camera onto the toolbox's 2D joints.

  /usr/bin/python3 scripts/totalcapture/convert_toolbox.py \\
      --annotations annot/totalcapture_train.pkl annot/totalcapture_validation.pkl \\
      --images images --out data/totalcapture_plain
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "lib"))
import plain_format  # noqa: E402  the plain format's writer, shared by the converters

ACTIONS = {1: "rom", 2: "walking", 3: "acting", 4: "running", 5: "freestyle"}
# The toolbox's joint order (its config.yaml, joints_filter) is mvpose's totalcapture16
# (lib/data/joints.cpp): its joints are written in the order they come.
TOTALCAPTURE16 = ["Hips", "RightUpLeg", "RightLeg", "RightFoot", "LeftUpLeg", "LeftLeg",
                  "LeftFoot", "Spine", "Neck", "Head", "LeftArm", "LeftForeArm", "LeftHand",
                  "RightArm", "RightForeArm", "RightHand"]
JOINTS = len(TOTALCAPTURE16)
IMAGE_SIZE = (1920, 1080)  # TotalCapture's videos, width x height


ConversionError = plain_format.ConversionError


def camera_of(raw, name, where):
    """A camera dict of plain_format.rig_yaml from the toolbox's (Human3.6M-style) record."""
    try:
        r = np.asarray(raw["R"], dtype=np.float64).reshape(3, 3)
        centre_mm = np.asarray(raw["T"], dtype=np.float64).reshape(3)
        fx, fy, cx, cy = (float(raw[k]) for k in ("fx", "fy", "cx", "cy"))
        k = np.asarray(raw["k"], dtype=np.float64).reshape(3)
        p = np.asarray(raw["p"], dtype=np.float64).reshape(2)
    except (KeyError, TypeError, ValueError) as e:
        raise ConversionError(f"{where}: camera record {e!r} (needs R, T, fx, fy, cx, cy, k, p)")
    if not np.isfinite(np.concatenate([r.ravel(), centre_mm, [fx, fy, cx, cy], k, p])).all():
        raise ConversionError(f"{where}: non-finite camera values")
    if abs(np.linalg.det(r) - 1.0) > 1e-6:
        raise ConversionError(f"{where}: R is not a rotation (det {np.linalg.det(r):.6f})")
    return dict(name=name, size=IMAGE_SIZE, R=r, t=-r @ centre_mm,
                K=np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]),
                dist=np.array([k[0], k[1], p[0], p[1], k[2]]), dist_model="opencv")


def project(camera, world_mm):
    """OpenCV's model, which with TotalCapture's single radial term is the toolbox's."""
    cam = world_mm @ camera["R"].T + camera["t"]
    x, y = cam[:, 0] / cam[:, 2], cam[:, 1] / cam[:, 2]
    k1, k2, p1, p2, k3 = camera["dist"]
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    k = camera["K"]
    return np.stack([k[0, 0] * xd + k[0, 2], k[1, 1] * yd + k[1, 2]], axis=1)


def read_items(paths):
    items = []
    for path in paths:
        loaded = plain_format.load_pickle(path, "the toolbox's annotations, one dict per image,",
                                          list)
        items += [(f"{path}: item {i}", item) for i, item in enumerate(loaded)]
    if not items:
        raise ConversionError("the annotation files hold no images")
    return items


def convert(options):
    frames = {}   # (subject, sequence, frame) -> {camera: view}
    cameras = {}  # camera name -> camera dict
    folders = {}  # (subject, sequence, camera) -> image folder
    worst_px = 0.0
    for where, item in read_items(options.annotations):
        try:
            subject = "s%d" % int(item["subject"])
            action = ACTIONS[int(item["action"])]
            sequence = "%s%d" % (action, int(item["subaction"]))
            frame = int(item["image_id"])
            camera_name = str(int(item["camera_id"]) + 1)
            image = str(item["image"])
            world = np.asarray(item["joints_gt"], dtype=np.float64).reshape(JOINTS, 3)
            labels = np.asarray(item["joints_2d"], dtype=np.float64).reshape(JOINTS, 2)
            corners = np.asarray(item["box"], dtype=np.float64).reshape(2, 2)
        except (KeyError, TypeError, ValueError) as e:
            raise ConversionError(f"{where}: {e!r} (needs subject, action, subaction, image_id, "
                                  "camera_id, image, joints_gt, joints_2d, box, camera)")
        camera = camera_of(item["camera"], camera_name, where)
        known = cameras.setdefault(camera_name, camera)
        if not (np.allclose(known["R"], camera["R"]) and np.allclose(known["t"], camera["t"])
                and np.allclose(known["K"], camera["K"])):
            raise ConversionError(f"{where}: camera {camera_name} differs from its earlier records")
        if not np.isfinite(world).all():
            raise ConversionError(f"{where}: non-finite 3D joints")
        error = np.linalg.norm(project(camera, world) - labels, axis=1).max()
        worst_px = max(worst_px, error)
        if error > options.max_reprojection_px:
            raise ConversionError(
                f"{where}: the 3D joints projected through camera {camera_name} land {error:.2f} "
                f"px from joints_2d (--max-reprojection-px {options.max_reprojection_px}): "
                "another convention?")
        folder = os.path.join(options.images, os.path.dirname(image))
        if folders.setdefault((subject, sequence, camera_name), folder) != folder:
            raise ConversionError(f"{where}: the images of {subject}/{sequence} camera "
                                  f"{camera_name} lie in two folders")
        if os.path.basename(image) != "%06d.jpg" % frame:
            raise ConversionError(f"{where}: image {image} is not frame {frame} as %06d.jpg")
        views = frames.setdefault((subject, sequence, frame), {})
        if camera_name in views:
            raise ConversionError(f"{where}: a second image of {subject}/{sequence} frame "
                                  f"{frame} from camera {camera_name}")
        left, top = corners.min(axis=0)
        right, bottom = corners.max(axis=0)
        views[camera_name] = dict(world_mm=world, where=where,
                                  box=[int(round(top)), int(round(left)), int(round(bottom)),
                                       int(round(right))])

    camera_names = sorted(cameras, key=int)
    subjects = sorted({k[0] for k in frames}, key=lambda s: int(s[1:]))
    sequences = sorted({k[1] for k in frames})
    table = dict(subject_idx=[], action_idx=[], frame_idx=[], joints_3d=[], bboxes=[])
    for key in sorted(frames, key=lambda k: (subjects.index(k[0]), k[1], k[2])):
        plain_format.append_instant(table, subjects.index(key[0]), sequences.index(key[1]),
                                    key[2], frames[key], camera_names,
                                    options.max_disagreement_mm, "/".join(map(str, key)))
    for folder in folders.values():
        if not os.path.isdir(folder):
            raise ConversionError(f"{folder}: no such image folder (--images {options.images})")

    # Everything is checked; now write: images first, the labels (what makes a dataset) last.
    for (subject, sequence, camera_name), folder in sorted(folders.items()):
        plain_format.place_image(folder, os.path.join(options.out, "processed", subject, sequence,
                                                      "imageSequence", camera_name), options.copy)
    rigs = [[cameras[c] for c in camera_names] for _ in subjects]
    sources = ", ".join(os.path.basename(a) for a in options.annotations)
    extra = (f"source: TotalCapture-Toolbox ({sources})\n"
             "image_file: \"%06d.jpg\"\nimage_first_index: 0\ndamaged_trials: []\n")
    labels_dir = plain_format.write_labels(options.out, subjects, camera_names, sequences, rigs,
                                           table, extra_meta=extra, joint_set="totalcapture16")
    print(f"wrote {len(table['frame_idx'])} frames, {len(subjects)} subjects, "
          f"{len(camera_names)} cameras, {len(sequences)} sequences to {labels_dir}; the 3D "
          f"joints reproject onto the 2D labels within {worst_px:.4f} px")


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--annotations", nargs="+", required=True,
                        help="the toolbox's totalcapture_*.pkl files")
    parser.add_argument("--images", required=True, help="the folder the items' image is in")
    parser.add_argument("--out", required=True, help="dataset root to write")
    parser.add_argument("--max-reprojection-px", type=float, default=1.0)
    parser.add_argument("--max-disagreement-mm", type=float, default=1.0)
    parser.add_argument("--copy", action="store_true", help="copy the frames instead of linking")
    options = parser.parse_args(argv[1:])
    return plain_format.run(convert, options, "convert_toolbox.py")


if __name__ == "__main__":
    sys.exit(main(sys.argv))
