#pragma once

// `mvpose synth`: writes a multi-view human dataset in mvpose's plain format (data/README.md:
// labels/meta.yaml, labels/cameras/<subject>.yaml or, with rig.per_sequence, one rig file per
// sequence labels/cameras/<subject>/<action>-<trial>.yaml, .npy arrays, JPEG images), so that
// training and evaluation run end to end with no download. Sequences are generated in parallel;
// every random draw is keyed by (seed, subject, action, trial, frame, camera), so the output is
// identical for any thread count.

#include <cstdint>
#include <string>
#include <vector>

#include "synth/motion.h"
#include "synth/render.h"
#include "synth/rigs.h"

namespace mvpose::synth {

struct SynthOptions {
  /// Seed of every random draw.
  uint64_t seed = 0;
  /// Worker threads (0: all cores). The output does not depend on it.
  int threads = 0;
  /// Subjects of the training split.
  std::vector<std::string> train_subjects = {"S1", "S5", "S6", "S7", "S8"};
  /// Subjects of the test split (unseen: their build and clothes differ from every training one).
  std::vector<std::string> test_subjects = {"S9", "S11"};
  /// Procedural actions (walking|reaching|crouching|sitting|waving).
  std::vector<std::string> actions = {"walking", "reaching", "crouching", "sitting", "waving"};
  /// Trials per action and subject (action names `<Action>-<trial>`).
  int trials = 2;
  /// Frames per sequence, at `fps`.
  int frames = 400;
  double fps = 50.0;
  /// Keep every n-th frame of training subjects.
  int train_frame_step = 1;
  /// Keep every n-th frame of test subjects (frame_idx keeps the original index).
  int test_frame_step = 4;
  /// Bounding-box margin around the projected joints, as a fraction of the box's longer side.
  double bbox_margin = 0.15;
  /// Write images (false: labels only).
  bool images = true;
  MotionOptions motion;
  RigOptions rig;
  RenderOptions render;

  /// seed, threads, data.*, motion.*, rig.* and render.* (the synth command reads them at the
  /// top level).
  template <typename Binder>
  void bind(Binder& b) {
    b("seed", seed, "seed of every random draw");
    b("threads", threads, "worker threads (0: all cores)");
    b("data.train_subjects", train_subjects, "training subjects");
    b("data.test_subjects", test_subjects, "test subjects (unseen)");
    b("data.actions", actions, "procedural actions: walking|reaching|crouching|sitting|waving");
    b("data.trials", trials, "trials per action and subject");
    b("data.frames", frames, "frames per sequence");
    b("data.fps", fps, "frame rate (Hz)");
    b("data.train_frame_step", train_frame_step, "keep every n-th frame of training subjects");
    b("data.test_frame_step", test_frame_step, "keep every n-th frame of test subjects");
    b("data.bbox_margin", bbox_margin,
      "bbox margin around projected joints (fraction of the longer side)");
    b("data.images", images, "write images (false: labels only)");
    b.section("motion", motion);
    b.section("rig", rig);
    b.section("render", render);
  }
  /// Throws mvpose::Error naming the key that is wrong.
  void check() const;
};

struct SynthSummary {
  int64_t frames = 0;              ///< rows of the label arrays
  int64_t images = 0;              ///< JPEG files written
  int64_t hidden_joint_views = 0;  ///< (frame, camera, joint) triples hidden by a nearer surface
  int64_t joint_views = 0;         ///< (frame, camera, joint) triples inside the image
  double seconds = 0.0;
};

/// Generates the dataset into a temporary folder beside `out_dir`, flushes it to disk once and
/// renames it to `out_dir` at the end, so nothing half-written is ever at `out_dir`. Throws
/// mvpose::Error if `out_dir` exists. `settings_yaml` (the resolved config) is stored in meta.yaml
/// under `generator`.
SynthSummary generate_dataset(const SynthOptions& options, const std::string& out_dir,
                              const std::string& settings_yaml = "");

}  // namespace mvpose::synth
