#include "synth/generator.h"

#include <spdlog/spdlog.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <atomic>
#include <chrono>
#include <exception>
#include <filesystem>
#include <functional>
#include <mutex>
#include <set>
#include <thread>

#include "core/enum_names.h"
#include "core/error.h"
#include "core/io.h"
#include "core/logging.h"
#include "core/npy.h"
#include "core/options.h"
#include "data/plain_format.h"
#include "data/transforms.h"
#include "synth/mocap.h"

namespace mvpose::synth {
namespace {

namespace fs = std::filesystem;

// What each random stream of the generator draws (the first key of Random::keyed). The values
// are fixed: changing one changes every dataset generated with it.
enum StreamKey : uint64_t {
  kBodyShapeStream = 1,
  kAppearanceStream = 2,
  kSubjectRigStream = 3,
  kMotionStream = 4,
  kSceneStream = 5,
  kBackgroundStream = 6,
  kViewStream = 7,
  kSequenceRigStream = 8,
};

// One entry of action_names before the trial suffix: a procedural action or a mocap clip.
struct ActionSpec {
  std::string name;  // "Walking", "Mocap_131_01"
  bool procedural = true;
  Action action = Action::kWalking;
  int clip = -1;
};

// A rig and how many of its cameras are in use (the views of the others are marked missing).
struct Studio {
  geometry::Rig rig;
  int active_cameras = 0;
};

struct Subject {
  std::string name;
  /// Every random draw of the subject is keyed by its name, not by its place in the subject
  /// lists: the same seed gives the same person for a name whatever else is generated with it,
  /// so a test subject stays the same when the training subjects change.
  uint64_t key = 0;
  bool test = false;
  BodyShape shape;
  Appearance appearance;
  Studio studio;
};

// Labels of one sequence, in frame order.
struct SequenceLabels {
  std::vector<int32_t> frame_idx;
  std::vector<float> joints;     // [F, 17, 3]
  std::vector<int32_t> bboxes;   // [F, C, 4]
  std::vector<uint8_t> visible;  // [F, C, 17]
  int64_t images = 0, hidden = 0, in_view = 0;
};

const std::vector<std::string>& h36m_subjects() {
  static const std::vector<std::string> names = {"S1", "S5", "S6", "S7", "S8", "S9", "S11"};
  return names;
}

// FNV-1a: a stable 64-bit key of a subject's name.
uint64_t name_key(const std::string& name) {
  uint64_t hash = 14695981039346656037ull;
  for (const unsigned char c : name) hash = (hash ^ c) * 1099511628211ull;
  return hash;
}

Studio subject_studio(const RigOptions& options, const std::string& name, uint64_t key,
                      uint64_t seed) {
  Studio studio;
  if (options.preset == "h36m") {
    studio.active_cameras = 4;
    if (!fs::exists(options.h36m_calibration)) {
      studio.rig = h36m_builtin_rig();
      return studio;
    }
    const auto& real = h36m_subjects();
    static const std::set<std::string> known = {"S1", "S2", "S3", "S4",  "S5", "S6",
                                                "S7", "S8", "S9", "S10", "S11"};
    const std::string subject = known.count(name) ? name : real[key % real.size()];
    studio.rig = h36m_rig_from_file(options.h36m_calibration, subject);
    // The synthetic studio renders square 1000 x 1000 frames for every camera, the real ones'
    // two extra rows of two cameras left out (as every dataset made so far was rendered).
    for (auto& camera : studio.rig.cameras) camera.height = camera.width;
    return studio;
  }
  if (options.preset == "totalcapture") {
    studio.active_cameras = 8;
    studio.rig = totalcapture_rig();
    return studio;
  }
  Random rng = Random::keyed(seed, {kSubjectRigStream, key});
  studio.rig = random_rig(options, rng, &studio.active_cameras);
  return studio;
}

// tlbr box of the projected joints plus a margin, clipped to the image and rounded outwards to
// whole pixels (data::grown_box); all zero when a joint is less than 10 cm in front of the camera
// or the box falls outside the image.
std::array<int32_t, 4> joint_bbox(const geometry::Camera& camera, const Joints& joints,
                                  double margin) {
  Eigen::Matrix3Xd world(3, joints.size());
  for (size_t j = 0; j < joints.size(); ++j) {
    if (camera.cam_from_world(joints[j]).z() < 100.0) return {0, 0, 0, 0};
    world.col(j) = joints[j];
  }
  const data::Box box = data::grown_box(data::projected_box(camera, world), margin, camera);
  if (box.empty()) return {0, 0, 0, 0};
  return {static_cast<int32_t>(std::floor(box.top)), static_cast<int32_t>(std::floor(box.left)),
          static_cast<int32_t>(std::ceil(box.bottom)), static_cast<int32_t>(std::ceil(box.right))};
}

void write_meta(const std::string& path, const SynthOptions& options,
                const std::vector<Subject>& subjects, const std::vector<std::string>& cameras,
                const std::vector<std::string>& actions, const std::string& settings_yaml) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "joint_set" << YAML::Value << "h36m17";
  out << YAML::Key << "world_unit" << YAML::Value << "mm";
  out << YAML::Key << "subject_names" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& s : subjects) out << YAML::DoubleQuoted << s.name;
  out << YAML::EndSeq;
  out << YAML::Key << "camera_names" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& c : cameras) out << YAML::DoubleQuoted << c;
  out << YAML::EndSeq;
  out << YAML::Key << "action_names" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& a : actions) out << YAML::DoubleQuoted << a;
  out << YAML::EndSeq;
  out << YAML::Key << "train_subjects" << YAML::Value << YAML::Flow << options.train_subjects;
  out << YAML::Key << "test_subjects" << YAML::Value << YAML::Flow << options.test_subjects;
  out << YAML::Key << "fps" << YAML::Value << options.fps;
  out << YAML::Key << "test_frame_step" << YAML::Value << options.test_frame_step;
  if (options.images)
    out << YAML::Key << "extra_labels" << YAML::Value
        << "joints_visible.npy: uint8 [F, C, J], 1 where no nearer surface hides the joint";
  if (!settings_yaml.empty())
    out << YAML::Key << "generator" << YAML::Value << YAML::Load(settings_yaml);
  out << YAML::EndMap;
  core::write_string_atomic(path, std::string(out.c_str()) + "\n");
}

}  // namespace

void SynthOptions::check() const {
  if (train_subjects.empty() && test_subjects.empty())
    throw Error("data.train_subjects and data.test_subjects are both empty: name some subjects");
  std::set<std::string> names;
  for (const auto& list : {train_subjects, test_subjects})
    for (const auto& name : list) {
      if (name.empty() || name.find('/') != std::string::npos)
        throw Error("data subject name '" + name + "' must be non-empty and contain no '/'");
      if (!names.insert(name).second)
        throw Error("subject '" + name + "' is listed twice in data.train_subjects/test_subjects");
    }
  if (motion.source != "mocap" && actions.empty())
    throw Error("data.actions is empty: name procedural actions or set motion.source=mocap");
  for (const auto& action : actions) core::parse_enum<Action>(action, "data.actions");
  if (trials < 1 || trials > 100) throw Error("data.trials must be in [1, 100]");
  if (frames < 1 || frames > 1000000) throw Error("data.frames must be in [1, 1000000]");
  if (!(fps > 0 && fps <= 1000)) throw Error("data.fps must be in (0, 1000]");
  if (train_frame_step < 1 || test_frame_step < 1)
    throw Error("data.train_frame_step and data.test_frame_step must be >= 1");
  if (!(bbox_margin >= 0 && bbox_margin <= 2)) throw Error("data.bbox_margin must be in [0, 2]");
  if (threads < 0) throw Error("threads must be >= 0 (0: all cores)");
  core::check_options(motion, "motion");
  core::check_options(rig, "rig");
  core::check_options(render, "render");
}

namespace {

// One sequence to render, with the studio it is filmed in: its subject's, or with
// rig.per_sequence a random rig of its own (same camera names and count, so every sample of the
// dataset has the same views).
struct Job {
  int subject, spec, trial;
  Studio studio;
};

// Everything decided before rendering: motion sources, subjects, sequences.
struct Plan {
  std::vector<MocapClip> clips;
  std::vector<ActionSpec> specs;
  std::vector<std::string> action_names;  // per (spec, trial): "<spec name>-<trial>"
  std::vector<Subject> subjects;          // training subjects, then test subjects
  std::vector<std::string> camera_names;
  std::vector<Job> jobs;
  int64_t total_views = 0;  // frames of all jobs, for the progress bar

  const std::string& action_of(const Job& job, int trials) const {
    return action_names[job.spec * trials + job.trial];
  }
};

Plan plan_dataset(const SynthOptions& options) {
  Plan plan;
  if (options.motion.source != "procedural")
    plan.clips = load_mocap_dir(options.motion.mocap_dir, options.motion.bvh_unit_mm,
                                options.motion.amc_fps);
  if (options.motion.source != "mocap")
    for (const auto& name : options.actions) {
      ActionSpec spec;
      spec.action = core::parse_enum<Action>(name, "data.actions");
      spec.name = display_name(spec.action);
      plan.specs.push_back(spec);
    }
  for (size_t c = 0; c < plan.clips.size(); ++c) {
    ActionSpec spec;
    spec.procedural = false;
    spec.clip = static_cast<int>(c);
    spec.name = "Mocap_" + plan.clips[c].name;
    std::replace(spec.name.begin(), spec.name.end(), '-', '_');
    plan.specs.push_back(spec);
  }
  for (const auto& spec : plan.specs)
    for (int k = 0; k < options.trials; ++k)
      plan.action_names.push_back(spec.name + "-" + std::to_string(k + 1));

  // Subjects: build, clothes and rig.
  for (const auto* list : {&options.train_subjects, &options.test_subjects})
    for (const auto& name : *list) {
      Subject s;
      s.name = name;
      s.test = list == &options.test_subjects;
      s.key = name_key(name);
      s.shape = random_body_shape(Random::keyed(options.seed, {kBodyShapeStream, s.key}).next(),
                                  options.motion.scale_sd, options.motion.bone_sd);
      s.appearance =
          random_appearance(Random::keyed(options.seed, {kAppearanceStream, s.key}).next(),
                            options.render.left_right_contrast);
      s.studio = subject_studio(options.rig, name, s.key, options.seed);
      s.studio.rig = scaled_rig(s.studio.rig, options.rig.image_scale);
      plan.subjects.push_back(s);
    }
  for (const auto& camera : plan.subjects[0].studio.rig.cameras)
    plan.camera_names.push_back(camera.name);

  for (int s = 0; s < static_cast<int>(plan.subjects.size()); ++s)
    for (int a = 0; a < static_cast<int>(plan.specs.size()); ++a)
      for (int k = 0; k < options.trials; ++k) {
        Studio studio = plan.subjects[s].studio;
        if (options.rig.per_sequence) {
          Random rng =
              Random::keyed(options.seed, {kSequenceRigStream, plan.subjects[s].key,
                                           static_cast<uint64_t>(a), static_cast<uint64_t>(k)});
          studio.rig = scaled_rig(random_rig(options.rig, rng, &studio.active_cameras),
                                  options.rig.image_scale);
        }
        plan.jobs.push_back({s, a, k, std::move(studio)});
        const int step = plan.subjects[s].test ? options.test_frame_step : options.train_frame_step;
        plan.total_views += static_cast<int64_t>((options.frames + step - 1) / step);
      }
  return plan;
}

// Renders one sequence's images into `temp` and returns its labels; `advance` is called once per
// frame, and a set `stop` ends the sequence early.
SequenceLabels render_sequence(const Plan& plan, const Job& job, const SynthOptions& options,
                               const std::string& temp, const std::atomic<bool>& stop,
                               const std::function<void()>& advance) {
  const Subject& subject = plan.subjects[job.subject];
  const Studio& studio = job.studio;
  const ActionSpec& spec = plan.specs[job.spec];
  const std::string& action = plan.action_of(job, options.trials);
  const int cameras = static_cast<int>(plan.camera_names.size());
  // The stream of one kind of draw for this sequence, with further keys (frame, camera).
  const auto stream = [&](StreamKey kind, std::initializer_list<uint64_t> more = {}) {
    std::vector<uint64_t> keys = {kind, subject.key, static_cast<uint64_t>(job.spec),
                                  static_cast<uint64_t>(job.trial)};
    keys.insert(keys.end(), more.begin(), more.end());
    return Random::keyed(options.seed, keys);
  };
  Random rng = stream(kMotionStream);
  const StageOptions& stage = options.motion.stage;
  const double facing = draw_facing(stage, rng);
  std::vector<Joints> motion;
  if (spec.procedural) {
    motion = procedural_motion(spec.action, subject.shape, options.frames, options.fps, facing,
                               stage, rng);
  } else {
    motion = sample_clip(plan.clips[spec.clip], options.frames, options.fps, rng);
    for (auto& frame : motion) frame = retarget(frame, subject.shape);
  }
  motion = place_in_volume(std::move(motion), facing, subject.shape.ankle_height, stage, rng);
  Random scene_rng = stream(kSceneStream);
  const auto occluders = random_occluders(studio.rig, studio.active_cameras,
                                          options.render.occluders, stage, scene_rng);
  std::vector<cv::Mat> backgrounds(cameras);
  if (options.images)
    for (int c = 0; c < studio.active_cameras; ++c) {
      Random bg_rng = stream(kBackgroundStream, {static_cast<uint64_t>(c)});
      backgrounds[c] = render_background(studio.rig.cameras[c], options.render, bg_rng);
      core::make_directories(
          fs::path(data::plain_image_path(temp, subject.name, action, plan.camera_names[c], 0))
              .parent_path()
              .string());
    }
  SequenceLabels labels;
  const int step = subject.test ? options.test_frame_step : options.train_frame_step;
  for (int f = 0; f < options.frames && !stop; f += step) {
    labels.frame_idx.push_back(f);
    for (const auto& p : motion[f])
      for (int a = 0; a < 3; ++a) labels.joints.push_back(static_cast<float>(p[a]));
    for (int c = 0; c < cameras; ++c) {
      const auto& camera = studio.rig.cameras[c];
      std::array<int32_t, 4> box{0, 0, 0, 0};
      if (c < studio.active_cameras) box = joint_bbox(camera, motion[f], options.bbox_margin);
      labels.bboxes.insert(labels.bboxes.end(), box.begin(), box.end());
      std::array<bool, joint::kCount> visible{};
      if (c < studio.active_cameras && options.images) {
        Random view_rng = stream(kViewStream, {static_cast<uint64_t>(f), static_cast<uint64_t>(c)});
        const RenderedView view =
            render_view(camera, backgrounds[c], motion[f], subject.appearance,
                        options.render.limb_colour, occluders, options.render, view_rng);
        visible = view.visible;
        const auto bytes = encode_jpeg(view.image, options.render.jpeg_quality);
        // Plain writes: the whole folder is flushed once and renamed at the end.
        core::write_file_plain(
            data::plain_image_path(temp, subject.name, action, plan.camera_names[c], f),
            bytes.data(), bytes.size());
        ++labels.images;
        Eigen::Matrix3Xd world(3, joint::kCount);
        for (int k = 0; k < joint::kCount; ++k) world.col(k) = motion[f][k];
        const Eigen::Matrix2Xd uv = camera.project(world, true);
        for (int k = 0; k < joint::kCount; ++k) {
          const bool inside = uv(0, k) >= 0 && uv(1, k) >= 0 && uv(0, k) <= camera.width - 1 &&
                              uv(1, k) <= camera.height - 1;
          labels.in_view += inside ? 1 : 0;
          labels.hidden += inside && !visible[k] ? 1 : 0;
        }
      }
      for (int k = 0; k < joint::kCount; ++k) labels.visible.push_back(visible[k] ? 1 : 0);
    }
    advance();
  }
  return labels;
}

// Renders every job of the plan on `threads` workers (0: all cores); the first error stops them
// all and is rethrown.
std::vector<SequenceLabels> render_all(const Plan& plan, const SynthOptions& options,
                                       const std::string& temp) {
  std::vector<SequenceLabels> results(plan.jobs.size());
  std::mutex mutex;
  core::Progress progress("synth", static_cast<size_t>(plan.total_views));
  const auto advance = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    progress.advance();
  };
  std::atomic<size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  const unsigned hardware = std::max(1u, std::thread::hardware_concurrency());
  const size_t workers =
      std::min<size_t>(plan.jobs.size(), options.threads > 0 ? options.threads : hardware);
  std::vector<std::thread> threads;
  for (size_t w = 0; w < workers; ++w)
    threads.emplace_back([&] {
      for (size_t j = next++; j < plan.jobs.size() && !failed; j = next++) {
        try {
          results[j] = render_sequence(plan, plan.jobs[j], options, temp, failed, advance);
        } catch (...) {
          std::lock_guard<std::mutex> lock(mutex);
          if (!failed.exchange(true)) error = std::current_exception();
        }
      }
    });
  for (auto& thread : threads) thread.join();
  if (failed) std::rethrow_exception(error);
  progress.finish();
  return results;
}

// Writes the label arrays, rig files and meta.yaml of the rendered sequences into `temp`.
SynthSummary write_labels(const Plan& plan, const std::vector<SequenceLabels>& results,
                          const SynthOptions& options, const std::string& temp,
                          const std::string& settings_yaml) {
  SynthSummary summary;
  std::vector<int32_t> subject_idx, action_idx, frame_idx, bboxes;
  std::vector<float> joints;
  std::vector<uint8_t> visible;
  for (size_t j = 0; j < plan.jobs.size(); ++j) {
    const auto& r = results[j];
    const int32_t action = plan.jobs[j].spec * options.trials + plan.jobs[j].trial;
    for (size_t f = 0; f < r.frame_idx.size(); ++f) {
      subject_idx.push_back(plan.jobs[j].subject);
      action_idx.push_back(action);
    }
    frame_idx.insert(frame_idx.end(), r.frame_idx.begin(), r.frame_idx.end());
    joints.insert(joints.end(), r.joints.begin(), r.joints.end());
    bboxes.insert(bboxes.end(), r.bboxes.begin(), r.bboxes.end());
    visible.insert(visible.end(), r.visible.begin(), r.visible.end());
    summary.images += r.images;
    summary.hidden_joint_views += r.hidden;
    summary.joint_views += r.in_view;
  }
  const int64_t rows = static_cast<int64_t>(frame_idx.size());
  const int64_t cameras = static_cast<int64_t>(plan.camera_names.size());
  const std::string labels = temp + "/labels/";
  core::write_npy(labels + "subject_idx.npy", core::make_npy(subject_idx, {rows}));
  core::write_npy(labels + "action_idx.npy", core::make_npy(action_idx, {rows}));
  core::write_npy(labels + "frame_idx.npy", core::make_npy(frame_idx, {rows}));
  core::write_npy(labels + "joints_3d.npy", core::make_npy(joints, {rows, joint::kCount, 3}));
  core::write_npy(labels + "bboxes.npy", core::make_npy(bboxes, {rows, cameras, 4}));
  // Visibility comes from rendering: labels without images leave it unknown (no file), where
  // zeros would say that every joint is hidden.
  if (options.images)
    core::write_npy(labels + "joints_visible.npy",
                    core::make_npy(visible, {rows, cameras, joint::kCount}));
  if (options.rig.per_sequence) {
    for (const auto& job : plan.jobs)
      geometry::write_rig_yaml(job.studio.rig,
                               data::sequence_rig_path(temp, plan.subjects[job.subject].name,
                                                       plan.action_of(job, options.trials)));
  } else {
    for (const auto& s : plan.subjects)
      geometry::write_rig_yaml(s.studio.rig, data::subject_rig_path(temp, s.name));
  }
  write_meta(labels + "meta.yaml", options, plan.subjects, plan.camera_names, plan.action_names,
             settings_yaml);
  summary.frames = rows;
  return summary;
}

}  // namespace

SynthSummary generate_dataset(const SynthOptions& options, const std::string& out_dir,
                              const std::string& settings_yaml) {
  options.check();
  const auto start = std::chrono::steady_clock::now();
  if (out_dir.empty()) throw Error("synth: --out is empty; give the dataset folder to create");
  if (fs::exists(out_dir))
    throw Error("synth: '" + out_dir + "' already exists; remove it or choose another --out");
  const Plan plan = plan_dataset(options);

  // Everything is written under a temporary name and renamed when complete.
  const std::string temp = out_dir + ".partial." + std::to_string(::getpid());
  fs::remove_all(temp);
  try {
    core::make_directories(temp + "/labels/cameras");
    const std::vector<SequenceLabels> results = render_all(plan, options, temp);
    SynthSummary summary = write_labels(plan, results, options, temp, settings_yaml);
    // Durable before it is visible: one flush of everything written, then the rename.
    core::sync_filesystem(temp);
    core::rename_durably(temp, out_dir);
    summary.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return summary;
  } catch (...) {
    std::error_code ignored;
    fs::remove_all(temp, ignored);
    throw;
  }
}

}  // namespace mvpose::synth
