#!/usr/bin/python3
"""Converts Human3.6M as mmpose's preprocessing writes it to mvpose's plain format.

Input (the layout of mmpose's tools/dataset_converters/preprocess_h36m.py):
- annotation files (.npz, read without pickle): `imgname` [N] (image paths relative to the image
  root, <S>/<S>_<Video>.<camera>/<S>_<Video>.<camera>_<frame>.jpg, frames numbered from 1),
  `S` [N, 17, 4] (3D joints in camera coordinates, metres, then a 1), and optionally `part`
  [N, 17, 3] (2D pixels and visibility), `center` [N, 2] and `scale` [N] (box centre in pixels
  and box side / 200);
- `cameras.pkl`: a dict keyed by (subject, camera id) of R (the transpose of cam_from_world), T
  (camera centre, world metres), f, c (pixels), k (k1, k2, k3), p (p1, p2), w, h; read with an
  unpickler that builds numpy arrays and nothing else;
- the images, under the image root.

Output: <out>/labels/ and <out>/processed/ as data/README.md describes. One plain-format row is
one instant (subject, video, frame) seen by every camera of --cameras (default: every camera the
annotations name); a camera without an image of that instant gets an all-zero box (a missing
view). Joints are reordered from mmpose's Human3.6M order (pelvis first) to h36m17 and written in
world millimetres; where several views give the same instant their world joints must agree
(--max-disagreement-mm). Boxes are the annotations' centre/scale squares, or, where the layout has
none (or with --boxes joints), the square around the projected 3D joints grown by --margin on each
side. The images are linked (absolute symbolic links; --copy copies them) to
processed/<S>/<action>/imageSequence/<camera>/img_<frame>.jpg.

Action names are the video files' names, "Directions 1" and mmpose's "Directions_1" becoming
"Directions-1" and "SittingDown" staying "SittingDown" (trial 0). They are not the numbered
sub-actions of learnable-triangulation's labels ("Directions-1", "Directions-2"), whose mapping to
video files differs per subject, so meta.yaml lists the damaged S9 trials in these names
(`damaged_trials`, from --damaged; none by default) instead of leaving mvpose to assume
learnable-triangulation's names.

Checked before anything is written: every image exists, every camera is in cameras.pkl, and the 3D
joints projected through the camera with Human3.6M's distortion formula land on the 2D labels
(`part`) within --max-reprojection-px. A failed check names the file and row and writes nothing.

Usage:
  /usr/bin/python3 scripts/h36m/convert_mmpose.py --annotations A.npz [B.npz ...] \\
      --cameras cameras.pkl --images IMAGE_ROOT --out OUT_ROOT [--cameras-order 54138969,...]
"""

import argparse
import os
import re
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "lib"))
import plain_format  # noqa: E402  the plain format's writer, shared by the converters

# mmpose's Human3.6M joint order (configs/_base_/datasets/h36m.py) and, for each joint of mvpose's
# h36m17 (lib/data/joints.cpp: RAnkle, RKnee, RHip, LHip, LKnee, LAnkle, Pelvis, Spine, Thorax,
# HeadTop, RWrist, RElbow, RShoulder, LShoulder, LElbow, LWrist, Nose), its index there.
MMPOSE_JOINTS = ["Pelvis", "RHip", "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "Spine",
                 "Thorax", "Nose", "HeadTop", "LShoulder", "LElbow", "LWrist", "RShoulder",
                 "RElbow", "RWrist"]
H36M17_JOINTS = ["RAnkle", "RKnee", "RHip", "LHip", "LKnee", "LAnkle", "Pelvis", "Spine",
                 "Thorax", "HeadTop", "RWrist", "RElbow", "RShoulder", "LShoulder", "LElbow",
                 "LWrist", "Nose"]
TO_H36M17 = [MMPOSE_JOINTS.index(name) for name in H36M17_JOINTS]

IMAGE_NAME = re.compile(r"^(S\d+)_(.+)\.(\w+)_(\d+)\.(jpg|jpeg|png)$")


ConversionError = plain_format.ConversionError


def read_cameras(path):
    """{(subject, camera id): camera dict of plain_format.rig_yaml} from mmpose's cameras.pkl."""
    raw = plain_format.load_pickle(path, "mmpose's cameras, keyed by (subject, camera id),", dict)
    cameras = {}
    for key, cam in raw.items():
        where = f"{path}: camera {key}"
        if not (isinstance(key, tuple) and len(key) == 2):
            raise ConversionError(f"{where}: the key is not (subject, camera id)")
        try:
            r_world_from_cam = np.asarray(cam["R"], dtype=np.float64).reshape(3, 3)
            centre_mm = 1000.0 * np.asarray(cam["T"], dtype=np.float64).reshape(3)
            f, c = (np.asarray(cam[k], dtype=np.float64).reshape(2) for k in ("f", "c"))
            k = np.asarray(cam["k"], dtype=np.float64).reshape(3)
            p = np.asarray(cam["p"], dtype=np.float64).reshape(2)
            size = (int(cam["w"]), int(cam["h"]))
        except (KeyError, TypeError, ValueError) as e:
            raise ConversionError(f"{where}: {e!r} (needs R, T, f, c, k, p, w, h)")
        values = np.concatenate([r_world_from_cam.ravel(), centre_mm, f, c, k, p])
        if not np.isfinite(values).all():
            raise ConversionError(f"{where}: non-finite values")
        if abs(np.linalg.det(r_world_from_cam) - 1.0) > 1e-6:
            raise ConversionError(
                f"{where}: R is not a rotation (det {np.linalg.det(r_world_from_cam):.6f})")
        r = r_world_from_cam.T  # cam_from_world
        cameras[(str(key[0]), str(key[1]))] = dict(
            name=str(key[1]), size=size, R=r, t=-r @ centre_mm,
            K=np.array([[f[0], 0.0, c[0]], [0.0, f[1], c[1]], [0.0, 0.0, 1.0]]),
            dist=np.array([k[0], k[1], p[0], p[1], k[2]]))
    return cameras


def project_h36m(camera, world_mm):
    """Pixels of world points [J, 3] through `camera` with Human3.6M's distortion formula
    (../shared h36m-cameras/SOURCE.md; geometry::DistortionModel::kH36M)."""
    x_cam = world_mm @ camera["R"].T + camera["t"]
    x, y = x_cam[:, 0] / x_cam[:, 2], x_cam[:, 1] / x_cam[:, 2]
    k1, k2, p1, p2, k3 = camera["dist"]
    r2 = x * x + y * y
    radial = 1.0 + k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
    tangential = p1 * y + p2 * x
    xd = x * (radial + tangential) + p2 * r2
    yd = y * (radial + tangential) + p1 * r2
    K = camera["K"]
    return np.stack([K[0, 0] * xd + K[0, 2], K[1, 1] * yd + K[1, 2]], axis=1)


def square_box(centre_x, centre_y, side):
    """(top, left, bottom, right) in whole pixels of a square of `side` around the centre."""
    half = side / 2.0
    return [int(round(centre_y - half)), int(round(centre_x - half)),
            int(round(centre_y + half)), int(round(centre_x + half))]


def action_name(video):
    """'Directions_1' or 'Directions 1' -> 'Directions-1'; 'SittingDown' stays as it is."""
    match = re.match(r"^(.*?)[ _](\d+)$", video)
    return f"{match.group(1)}-{match.group(2)}" if match else video


def read_annotations(paths, cameras, image_root, options):
    """The instants of every annotation file: {(subject, action, frame): {camera: view}}, where a
    view holds world_mm [17, 3] (h36m17 order), box and image path; and the largest distance
    between a projected 3D joint and its 2D label (NaN without labels)."""
    instants = {}
    worst_px = float("nan")
    for path in paths:
        try:
            data = np.load(path, allow_pickle=False)
            names = [str(n) for n in data["imgname"]]
            joints_cam = np.asarray(data["S"], dtype=np.float64)
        except (OSError, KeyError, ValueError) as e:
            raise ConversionError(f"{path}: cannot read an mmpose annotation file ({e!r}; needs "
                                  "imgname and S)")
        rows = len(names)
        if joints_cam.shape[:2] != (rows, 17) or joints_cam.shape[2] < 3:
            raise ConversionError(
                f"{path}: S has shape {joints_cam.shape}, expected ({rows}, 17, 4)")
        part = np.asarray(data["part"], dtype=np.float64) if "part" in data.files else None
        if part is not None and part.shape[:2] != (rows, 17):
            raise ConversionError(f"{path}: part has shape {part.shape}, expected ({rows}, 17, 3)")
        boxes_given = options.boxes == "labels" and "center" in data.files and "scale" in data.files
        if boxes_given:
            centre = np.asarray(data["center"], dtype=np.float64).reshape(rows, 2)
            scale = np.asarray(data["scale"], dtype=np.float64).reshape(rows)
        for row, name in enumerate(names):
            where = f"{path}: row {row} ({name})"
            match = IMAGE_NAME.match(os.path.basename(name))
            if not match:
                raise ConversionError(f"{where}: the image name is not "
                                      "<S>_<video>.<camera>_<frame>.jpg")
            subject, video, camera_id = match.group(1), match.group(2), match.group(3)
            frame = int(match.group(4))
            if frame < 1:
                raise ConversionError(f"{where}: frame numbers start at 1")
            camera = cameras.get((subject, camera_id))
            if camera is None:
                raise ConversionError(f"{where}: no camera ({subject}, {camera_id}) in --cameras")
            if not np.isfinite(joints_cam[row, :, :3]).all():
                raise ConversionError(f"{where}: non-finite 3D joints")
            # X_world = R_camᵀ X_cam + centre, with R_cam = cam_from_world.
            world = (joints_cam[row, :, :3] * 1000.0 - camera["t"]) @ camera["R"]
            projected = project_h36m(camera, world)
            if part is not None:
                error = np.linalg.norm(projected - part[row, :, :2], axis=1).max()
                worst_px = error if not worst_px >= error else worst_px
                if not error <= options.max_reprojection_px:
                    raise ConversionError(
                        f"{where}: the 3D joints projected through camera {camera_id} land "
                        f"{error:.3f} px from the 2D labels (--max-reprojection-px "
                        f"{options.max_reprojection_px}): S, part and cameras.pkl disagree")
            if boxes_given:
                box = square_box(centre[row, 0], centre[row, 1], 200.0 * scale[row])
            else:
                low, high = projected.min(axis=0), projected.max(axis=0)
                side = (high - low).max() * (1.0 + 2.0 * options.margin)
                box = square_box((low[0] + high[0]) / 2.0, (low[1] + high[1]) / 2.0, side)
            if not (box[2] > box[0] and box[3] > box[1]):
                raise ConversionError(f"{where}: empty box {box}")
            image = os.path.join(image_root, name)
            if not os.path.isfile(image):
                raise ConversionError(f"{where}: image {image} not found")
            key = (subject, action_name(video), frame - 1)
            views = instants.setdefault(key, {})
            if camera_id in views:
                raise ConversionError(f"{where}: a second image of {key} from camera {camera_id}")
            views[camera_id] = dict(world_mm=world[TO_H36M17], box=box, image=image, where=where)
    if not instants:
        raise ConversionError("the annotation files hold no rows")
    return instants, worst_px


def convert(options):
    cameras = read_cameras(options.cameras)
    instants, worst_px = read_annotations(options.annotations, cameras, options.images, options)
    seen_cameras = sorted({c for views in instants.values() for c in views})
    camera_names = options.cameras_order.split(",") if options.cameras_order else seen_cameras
    unknown = sorted(set(seen_cameras) - set(camera_names))
    if unknown:
        print(f"convert_mmpose.py: images of cameras {', '.join(unknown)} are left out "
              "(not in --cameras-order)", file=sys.stderr)
    subjects = sorted({s for s, _, _ in instants}, key=lambda s: (len(s), s))
    actions = sorted({a for _, a, _ in instants})
    for subject in subjects:
        for camera_id in camera_names:
            if (subject, camera_id) not in cameras:
                raise ConversionError(f"{options.cameras}: no camera ({subject}, {camera_id})")

    keys = sorted(instants, key=lambda k: (subjects.index(k[0]), k[1], k[2]))
    table = dict(subject_idx=[], action_idx=[], frame_idx=[], joints_3d=[], bboxes=[])
    links = []
    for key in keys:
        views = {c: v for c, v in instants[key].items() if c in camera_names}
        if not views:
            continue
        plain_format.append_instant(table, subjects.index(key[0]), actions.index(key[1]), key[2],
                                    views, camera_names, options.max_disagreement_mm, key)
        for camera_id, view in views.items():
            links.append((view["image"], os.path.join(
                options.out, "processed", key[0], key[1], "imageSequence", camera_id,
                "img_%06d.jpg" % (key[2] + 1))))

    damaged = [d for d in options.damaged.split(",") if d] if options.damaged else []
    for item in damaged:
        subject, _, action = item.partition("/")
        if subject not in subjects or action not in actions:
            raise ConversionError(f"--damaged: '{item}' is not a converted <subject>/<action> "
                                  f"(actions: {', '.join(actions)})")

    # Everything is checked; now write: images first, the labels (what makes a dataset) last.
    for source, target in links:
        plain_format.place_image(source, target, options.copy)
    rigs = [[cameras[(subject, c)] for c in camera_names] for subject in subjects]
    sources = ", ".join(os.path.basename(a) for a in options.annotations)
    extra = (f"source: mmpose Human3.6M ({sources})\naction_names_from: video files\n"
             "damaged_trials: " + plain_format.quoted_list(damaged) + "\n")
    labels_dir = plain_format.write_labels(options.out, subjects, camera_names, actions, rigs,
                                           table, extra_meta=extra)
    missing = sum(1 for row in table["bboxes"] for box in row if not any(box))
    print(f"wrote {len(keys)} instants ({len(links)} images, {missing} missing views), "
          f"{len(subjects)} subjects, {len(camera_names)} cameras, {len(actions)} actions to "
          f"{labels_dir}; the 3D joints reproject onto the 2D labels within {worst_px:.4f} px")


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--annotations", nargs="+", required=True, help="mmpose .npz files")
    parser.add_argument("--cameras", required=True, help="mmpose's cameras.pkl")
    parser.add_argument("--images", required=True, help="the folder imgname is relative to")
    parser.add_argument("--out", required=True, help="dataset root to write")
    parser.add_argument("--cameras-order", default="",
                        help="camera ids in view order (default: those of the images, sorted)")
    parser.add_argument("--boxes", choices=["labels", "joints"], default="labels",
                        help="labels: the annotations' centre/scale where present; joints: "
                             "around the projected 3D joints")
    parser.add_argument("--margin", type=float, default=0.15,
                        help="--boxes joints (or no centre/scale): growth per side, a fraction")
    parser.add_argument("--max-reprojection-px", type=float, default=1.0)
    parser.add_argument("--max-disagreement-mm", type=float, default=1.0)
    parser.add_argument("--damaged", default="",
                        help="sequences to leave out by default, as S9/Greeting,... (these names)")
    parser.add_argument("--copy", action="store_true", help="copy the images instead of linking")
    options = parser.parse_args(argv[1:])
    if not options.margin >= 0:
        parser.error("--margin must be >= 0")
    return plain_format.run(convert, options, "convert_mmpose.py")


if __name__ == "__main__":
    sys.exit(main(sys.argv))
