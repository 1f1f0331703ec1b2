"""Writing mvpose's plain dataset format (data/README.md) from Python: the labels folder's
meta.yaml, rig files and .npy arrays, and reading the pickles other tools write. Shared by the
converters of this folder and scripts/totalcapture/; numpy only.

Every file is written beside its final name and renamed into place, so an interrupted converter
leaves either the old file or the new one, never half of one.
"""

import os
import pickle
import shutil
import sys

import numpy as np


class ConversionError(Exception):
    """Input a converter cannot turn into the plain format; its message names the file."""


def load_pickle(path, what, expected_type):
    """The object in the pickle at `path` (numpy arrays and Python's own types only), which must
    be an `expected_type`; ConversionError naming the file and `what` it should hold otherwise."""
    try:
        with open(path, "rb") as f:
            loaded = NumpyOnlyUnpickler(f).load()
    except (OSError, pickle.UnpicklingError, EOFError, ValueError) as e:
        raise ConversionError(f"{path}: cannot read {what} ({e})")
    if not isinstance(loaded, expected_type):
        raise ConversionError(f"{path}: expected {what} as a {expected_type.__name__}")
    return loaded


def place_image(source, target, copy):
    """Puts an image file or folder of the source layout at `target` in the plain layout: a
    symbolic link to it, or with `copy` a copy; whatever was at `target` is replaced."""
    os.makedirs(os.path.dirname(target), exist_ok=True)
    if os.path.islink(target) or os.path.isfile(target):
        os.remove(target)
    elif os.path.isdir(target):
        shutil.rmtree(target)
    if not copy:
        os.symlink(os.path.abspath(source), target)
    elif os.path.isdir(source):
        shutil.copytree(source, target)
    else:
        shutil.copyfile(source, target)


def run(convert, options, program):
    """A converter's exit status: convert(options), a ConversionError reported as one line."""
    try:
        convert(options)
    except ConversionError as e:
        sys.stderr.write(f"{program}: {e}\n")
        return 1
    return 0


class NumpyOnlyUnpickler(pickle.Unpickler):
    """Builds numpy arrays and scalars and refuses every other class a pickle may name."""

    ALLOWED = {("numpy.core.multiarray", "_reconstruct"), ("numpy", "ndarray"),
               ("numpy", "dtype"), ("numpy.core.multiarray", "scalar"),
               ("numpy._core.multiarray", "_reconstruct"), ("numpy._core.multiarray", "scalar")}

    def find_class(self, module, name):
        if (module, name) in self.ALLOWED:
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"refusing to build {module}.{name}")


def atomic_write_bytes(path, data):
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def atomic_save_npy(path, array):
    tmp = path + ".tmp.npy"
    np.save(tmp, np.ascontiguousarray(array))
    os.replace(tmp, path)


def number(x):
    return repr(float(x))


def matrix(m):
    return "[" + ", ".join("[" + ", ".join(number(v) for v in row) + "]" for row in m) + "]"


def quoted_list(names):
    return "[" + ", ".join('"' + str(n) + '"' for n in names) + "]"


def rig_yaml(cameras):
    """A rig file (geometry::read_rig_yaml) of `cameras`: dicts with name, size (width, height),
    K (3x3), R (3x3 cam_from_world), t (3, millimetres), dist ([k1, k2, p1, p2, k3]) and
    optionally dist_model (the formula dist is for: h36m, Human3.6M's own, by default, or
    opencv)."""
    lines = ["cameras:"]
    for cam in cameras:
        width, height = cam["size"]
        lines += [
            '  - name: "%s"' % cam["name"],
            "    image_size: [%d, %d]" % (width, height),
            "    K: " + matrix(np.asarray(cam["K"], dtype=np.float64).reshape(3, 3)),
            "    R: " + matrix(np.asarray(cam["R"], dtype=np.float64).reshape(3, 3)),
            "    t: [" + ", ".join(number(v) for v in np.asarray(cam["t"]).reshape(3)) + "]",
            "    dist: [" + ", ".join(number(v) for v in np.asarray(cam["dist"]).reshape(5)) + "]",
            "    dist_model: " + cam.get("dist_model", "h36m"),
        ]
    return "\n".join(lines) + "\n"


def append_instant(table, subject_idx, action_idx, frame, views, camera_names,
                   max_disagreement_mm, what):
    """Appends one time instant to `table` (the arrays write_labels takes): `views` maps a camera
    name to dict(world_mm [J, 3], box [top, left, bottom, right], where); its world joints are
    the views' mean once they agree within max_disagreement_mm, and a camera of `camera_names`
    without a view gets the all-zero box of a missing view."""
    worlds = np.stack([v["world_mm"] for v in views.values()])
    disagreement = np.linalg.norm(worlds - worlds.mean(axis=0), axis=2).max()
    if disagreement > max_disagreement_mm:
        raise ConversionError(
            f"{next(iter(views.values()))['where']}: the views of {what} give world joints "
            f"{disagreement:.2f} mm apart (--max-disagreement-mm {max_disagreement_mm})")
    table["subject_idx"].append(subject_idx)
    table["action_idx"].append(action_idx)
    table["frame_idx"].append(frame)
    table["joints_3d"].append(worlds.mean(axis=0))
    table["bboxes"].append([views[c]["box"] if c in views else [0, 0, 0, 0] for c in camera_names])


def write_labels(out, subjects, cameras, actions, rigs, table, extra_meta="",
                 joint_set="h36m17"):
    """Writes <out>/labels/: meta.yaml (`joint_set`, world millimetres), one rig file per
    subject (`rigs[s]`: the camera dicts of rig_yaml, in `cameras` order) and the arrays of
    `table` (subject_idx, action_idx, frame_idx [F], joints_3d [F, J, 3] in the joint set's
    order, bboxes [F, C, 4] top, left, bottom, right). `extra_meta` is appended to meta.yaml as
    is."""
    labels_dir = os.path.join(out, "labels")
    os.makedirs(os.path.join(labels_dir, "cameras"), exist_ok=True)
    meta = (
        "joint_set: " + joint_set + "\n"
        "world_unit: mm\n"
        "subject_names: " + quoted_list(subjects) + "\n"
        "camera_names: " + quoted_list(cameras) + "\n"
        "action_names: " + quoted_list(actions) + "\n" + extra_meta
    )
    atomic_write_bytes(os.path.join(labels_dir, "meta.yaml"), meta.encode())
    for subject, rig in zip(subjects, rigs):
        atomic_write_bytes(os.path.join(labels_dir, "cameras", subject + ".yaml"),
                           rig_yaml(rig).encode())
    for key, dtype in (("subject_idx", "<i4"), ("action_idx", "<i4"), ("frame_idx", "<i4"),
                       ("joints_3d", "<f4")):
        atomic_save_npy(os.path.join(labels_dir, key + ".npy"),
                        np.asarray(table[key]).astype(dtype))
    boxes = np.asarray(table["bboxes"])
    box_type = "<i2" if boxes.size == 0 or np.abs(boxes).max() < 2 ** 15 else "<i4"
    atomic_save_npy(os.path.join(labels_dir, "bboxes.npy"), boxes.astype(box_type))
    return labels_dir
