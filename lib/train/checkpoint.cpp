#include "train/checkpoint.h"

#include <ATen/CPUGeneratorImpl.h>
#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <sstream>

#include "core/crc32.h"
#include "core/error.h"
#include "core/io.h"
#include "models/state_dict.h"

namespace mvpose::train {
namespace {

constexpr char kMagic[8] = {'M', 'V', 'P', 'O', 'S', 'E', 'C', 'K'};
constexpr uint32_t kFormatVersion = 1;
constexpr size_t kHeaderSize = sizeof kMagic + 4 + 8 + 4;

// Little-endian writer and bounds-checked reader of the payload.
class ByteWriter {
 public:
  void u32(uint32_t v) { integer(v, 4); }
  void u64(uint64_t v) { integer(v, 8); }
  void i64(int64_t v) { integer(static_cast<uint64_t>(v), 8); }
  void bytes(const std::string& s) {
    u64(s.size());
    out_ += s;
  }
  void raw(const void* data, size_t size) { out_.append(static_cast<const char*>(data), size); }
  std::string& str() { return out_; }

 private:
  void integer(uint64_t v, int size) {
    for (int i = 0; i < size; ++i) out_ += static_cast<char>((v >> (8 * i)) & 0xff);
  }
  std::string out_;
};

class ByteReader {
 public:
  ByteReader(const char* data, size_t size, std::string origin)
      : data_(data), size_(size), origin_(std::move(origin)) {}
  uint32_t u32() { return static_cast<uint32_t>(integer(4)); }
  uint64_t u64() { return integer(8); }
  int64_t i64() { return static_cast<int64_t>(integer(8)); }
  std::string bytes() {
    const uint64_t size = u64();
    const char* data = take(size);
    return std::string(data, size);
  }
  const char* take(uint64_t size) {
    if (size > size_ - position_)
      throw Error(origin_ + ": corrupt checkpoint (a record runs past the end of its data)");
    const char* data = data_ + position_;
    position_ += size;
    return data;
  }
  bool done() const { return position_ == size_; }

 private:
  uint64_t integer(int size) {
    const auto* p = reinterpret_cast<const unsigned char*>(take(size));
    uint64_t v = 0;
    for (int i = 0; i < size; ++i) v |= static_cast<uint64_t>(p[i]) << (8 * i);
    return v;
  }
  const char* data_;
  size_t size_;
  size_t position_ = 0;
  std::string origin_;
};

// Tensors as name, scalar type, sizes and raw contiguous bytes: no dependence on a serialiser
// whose format may change between LibTorch versions.
std::string encode_tensors(const std::map<std::string, torch::Tensor>& tensors) {
  ByteWriter out;
  out.u64(tensors.size());
  for (const auto& [name, tensor] : tensors) {
    if (tensor.is_sparse() || tensor.is_quantized() || tensor.is_complex())
      throw Error("checkpoint: tensor '" + name +
                  "' is sparse, quantized or complex; not supported");
    const auto cpu = tensor.detach().to(torch::kCPU).contiguous();
    out.bytes(name);
    out.u32(static_cast<uint32_t>(cpu.scalar_type()));
    out.u64(cpu.dim());
    for (const int64_t size : cpu.sizes()) out.i64(size);
    const size_t nbytes = cpu.numel() * cpu.element_size();
    out.u64(nbytes);
    out.raw(cpu.data_ptr(), nbytes);
  }
  return std::move(out.str());
}

std::map<std::string, torch::Tensor> decode_tensors(const std::string& bytes,
                                                    const std::string& origin) {
  ByteReader in(bytes.data(), bytes.size(), origin);
  std::map<std::string, torch::Tensor> tensors;
  const uint64_t count = in.u64();
  for (uint64_t i = 0; i < count; ++i) {
    const std::string name = in.bytes();
    const auto type = static_cast<c10::ScalarType>(in.u32());
    const uint64_t dims = in.u64();
    if (dims > 64) throw Error(origin + ": corrupt checkpoint (tensor '" + name + "')");
    std::vector<int64_t> sizes(dims);
    for (auto& size : sizes) size = in.i64();
    const uint64_t nbytes = in.u64();
    const char* data = in.take(nbytes);
    auto tensor = torch::empty(sizes, torch::TensorOptions().dtype(type));
    if (static_cast<uint64_t>(tensor.numel() * tensor.element_size()) != nbytes)
      throw Error(origin + ": corrupt checkpoint (tensor '" + name + "' has the wrong size)");
    std::memcpy(tensor.data_ptr(), data, nbytes);
    tensors.emplace(name, std::move(tensor));
  }
  return tensors;
}

std::string encode_meta(const Checkpoint& checkpoint) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "stage" << YAML::Value << checkpoint.stage;
  out << YAML::Key << "stage_index" << YAML::Value << checkpoint.stage_index;
  out << YAML::Key << "epoch" << YAML::Value << checkpoint.epoch;
  out << YAML::Key << "batch" << YAML::Value << checkpoint.batch;
  out << YAML::Key << "step" << YAML::Value << checkpoint.step;
  out << YAML::Key << "scheduler_epoch" << YAML::Value << checkpoint.scheduler.epoch;
  out << YAML::Key << "scheduler_lr" << YAML::Value << YAML::Precision(17)
      << checkpoint.scheduler.lr;
  out << YAML::Key << "counters" << YAML::Value << YAML::BeginMap;
  for (const auto& [name, value] : checkpoint.counters)
    out << YAML::Key << name << YAML::Value << YAML::Precision(17) << value;
  out << YAML::EndMap;
  out << YAML::Key << "has_metric" << YAML::Value << std::isfinite(checkpoint.metric);
  out << YAML::Key << "metric" << YAML::Value << YAML::Precision(17)
      << (std::isfinite(checkpoint.metric) ? checkpoint.metric : 0.0);
  out << YAML::EndMap;
  return out.c_str();
}

void decode_meta(const std::string& text, const std::string& origin, Checkpoint* checkpoint) {
  try {
    const YAML::Node meta = YAML::Load(text);
    checkpoint->stage = meta["stage"].as<std::string>();
    checkpoint->stage_index = meta["stage_index"].as<int64_t>();
    checkpoint->epoch = meta["epoch"].as<int64_t>();
    checkpoint->batch = meta["batch"].as<int64_t>();
    checkpoint->step = meta["step"].as<int64_t>();
    checkpoint->scheduler.epoch = meta["scheduler_epoch"].as<int64_t>();
    checkpoint->scheduler.lr = meta["scheduler_lr"].as<double>();
    for (const auto& counter : meta["counters"])
      checkpoint->counters[counter.first.as<std::string>()] = counter.second.as<double>();
    checkpoint->metric = meta["has_metric"].as<bool>() ? meta["metric"].as<double>()
                                                       : std::numeric_limits<double>::quiet_NaN();
  } catch (const YAML::Exception& e) {
    throw Error(origin + ": corrupt checkpoint (meta section: " + e.msg + ")");
  }
}

// Deletes all but the newest `keep_last` step checkpoints in `dir`.
void prune_step_checkpoints(const std::string& dir, int64_t keep_last) {
  const auto existing = list_checkpoints(dir);
  const auto keep = static_cast<size_t>(keep_last);
  for (size_t i = 0; i + keep < existing.size(); ++i) {
    std::error_code error;
    std::filesystem::remove(existing[i], error);
    if (error) spdlog::warn("cannot delete old checkpoint {}: {}", existing[i], error.message());
  }
}

bool better(double candidate, double best, bool lower_is_better) {
  if (!std::isfinite(candidate)) return false;
  if (!std::isfinite(best)) return true;
  return lower_is_better ? candidate < best : candidate > best;
}

}  // namespace

Checkpoint capture_checkpoint(const torch::nn::Module& model,
                              const torch::optim::Optimizer* optimizer) {
  Checkpoint checkpoint;
  for (const auto& item : model.named_parameters()) checkpoint.model[item.key()] = item.value();
  for (const auto& item : model.named_buffers())
    if (item.value().defined()) checkpoint.model[item.key()] = item.value();
  for (auto& [name, tensor] : checkpoint.model) tensor = tensor.detach().to(torch::kCPU).clone();
  if (optimizer) {
    torch::serialize::OutputArchive archive;
    optimizer->save(archive);
    std::ostringstream bytes;
    archive.save_to(bytes);
    checkpoint.optimizer = bytes.str();
  }
  at::Generator generator = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(generator.mutex());
  checkpoint.torch_rng = generator.get_state();
  return checkpoint;
}

void restore_checkpoint(const Checkpoint& checkpoint, torch::nn::Module& model,
                        torch::optim::Optimizer* optimizer, const std::string& origin) {
  models::load_state_dict(model, checkpoint.model, origin);
  if (optimizer) {
    if (checkpoint.optimizer.empty())
      throw Error(origin + ": the checkpoint holds no optimiser state to restore");
    try {
      c10::optional<torch::Device> device;
      for (const auto& group : optimizer->param_groups())
        if (!group.params().empty()) device = group.params().front().device();
      torch::serialize::InputArchive archive;
      archive.load_from(checkpoint.optimizer.data(), checkpoint.optimizer.size(), device);
      optimizer->load(archive);
    } catch (const c10::Error& e) {
      throw Error(origin +
                  ": the optimiser state does not fit this optimiser (another algorithm "
                  "or parameter list?): " +
                  e.what_without_backtrace());
    }
  }
  if (checkpoint.torch_rng.defined()) {
    at::Generator generator = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(generator.mutex());
    try {
      generator.set_state(checkpoint.torch_rng);
    } catch (const c10::Error& e) {
      throw Error(origin +
                  ": cannot restore the torch CPU generator: " + e.what_without_backtrace());
    }
  }
}

std::string rng_state(const std::mt19937_64& rng) {
  std::ostringstream out;
  out << rng;
  return out.str();
}

void restore_rng(std::mt19937_64& rng, const std::string& state) {
  std::istringstream in(state);
  std::mt19937_64 restored;
  in >> restored;
  if (in.fail()) throw Error("cannot restore the random generator: malformed state text");
  rng = restored;
}

std::string encode_checkpoint(const Checkpoint& checkpoint) {
  std::map<std::string, torch::Tensor> rng_tensors;
  if (checkpoint.torch_rng.defined()) rng_tensors["cpu"] = checkpoint.torch_rng;
  const std::vector<std::pair<std::string, std::string>> sections = {
      {"meta", encode_meta(checkpoint)},
      {"config", checkpoint.config_yaml},
      {"rng", checkpoint.rng},
      {"torch_rng", encode_tensors(rng_tensors)},
      {"model", encode_tensors(checkpoint.model)},
      {"optimizer", checkpoint.optimizer}};
  ByteWriter payload;
  payload.u32(static_cast<uint32_t>(sections.size()));
  for (const auto& [name, data] : sections) {
    payload.bytes(name);
    payload.bytes(data);
  }
  ByteWriter file;
  file.raw(kMagic, sizeof kMagic);
  file.u32(kFormatVersion);
  file.u64(payload.str().size());
  file.u32(core::crc32(payload.str().data(), payload.str().size()));
  file.raw(payload.str().data(), payload.str().size());
  return std::move(file.str());
}

Checkpoint decode_checkpoint(const std::string& bytes, const std::string& origin) {
  const std::string advice = "; resume from an earlier checkpoint";
  if (bytes.size() < kHeaderSize || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) {
    if (bytes.size() < kHeaderSize &&
        std::memcmp(bytes.data(), kMagic, std::min(bytes.size(), sizeof kMagic)) == 0)
      throw Error(origin + ": truncated checkpoint (" + std::to_string(bytes.size()) +
                  " bytes, shorter than its header)" + advice);
    throw Error(origin + ": not an mvpose checkpoint (bad magic bytes)");
  }
  ByteReader header(bytes.data() + sizeof kMagic, kHeaderSize - sizeof kMagic, origin);
  const uint32_t version = header.u32();
  const uint64_t payload_size = header.u64();
  const uint32_t checksum = header.u32();
  if (version != kFormatVersion)
    throw Error(origin + ": checkpoint format version " + std::to_string(version) +
                " is not supported (this build reads version " + std::to_string(kFormatVersion) +
                ")");
  const uint64_t present = bytes.size() - kHeaderSize;
  if (present < payload_size)
    throw Error(origin + ": truncated checkpoint (" + std::to_string(present) + " of " +
                std::to_string(payload_size) + " payload bytes)" + advice);
  if (present > payload_size)
    throw Error(origin + ": corrupt checkpoint (" + std::to_string(present - payload_size) +
                " bytes after the payload)" + advice);
  const char* payload = bytes.data() + kHeaderSize;
  if (core::crc32(payload, payload_size) != checksum)
    throw Error(origin + ": corrupt checkpoint (CRC-32 checksum mismatch)" + advice);

  ByteReader in(payload, payload_size, origin);
  std::map<std::string, std::string> sections;
  const uint32_t count = in.u32();
  for (uint32_t i = 0; i < count; ++i) {
    std::string name = in.bytes();
    sections[name] = in.bytes();
  }
  for (const char* required : {"meta", "config", "rng", "torch_rng", "model", "optimizer"})
    if (!sections.count(required))
      throw Error(origin + ": corrupt checkpoint (no '" + std::string(required) + "' section)");
  Checkpoint checkpoint;
  decode_meta(sections["meta"], origin, &checkpoint);
  checkpoint.config_yaml = sections["config"];
  checkpoint.rng = sections["rng"];
  const auto rng_tensors = decode_tensors(sections["torch_rng"], origin);
  if (rng_tensors.count("cpu")) checkpoint.torch_rng = rng_tensors.at("cpu");
  checkpoint.model = decode_tensors(sections["model"], origin);
  checkpoint.optimizer = sections["optimizer"];
  return checkpoint;
}

void save_checkpoint(const std::string& path, const Checkpoint& checkpoint) {
  core::write_string_atomic(path, encode_checkpoint(checkpoint));
}

Checkpoint load_checkpoint(const std::string& path) {
  if (!std::filesystem::exists(path)) throw Error("checkpoint not found: " + path);
  return decode_checkpoint(core::read_file(path, "checkpoint"), path);
}

std::vector<std::string> list_checkpoints(const std::string& dir) {
  std::vector<std::pair<int64_t, std::string>> found;
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator(dir, error)) {
    const std::string name = entry.path().filename().string();
    // step_<digits>.ckpt exactly: temporary files of an interrupted write are not checkpoints.
    const std::string prefix = "step_", suffix = ".ckpt";
    if (name.size() <= prefix.size() + suffix.size() || name.rfind(prefix, 0) != 0 ||
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
      continue;
    const std::string digits =
        name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
    if (digits.find_first_not_of("0123456789") != std::string::npos) continue;
    found.emplace_back(std::stoll(digits), entry.path().string());
  }
  std::sort(found.begin(), found.end());
  std::vector<std::string> paths;
  for (auto& item : found) paths.push_back(std::move(item.second));
  return paths;
}

CheckpointStore::CheckpointStore(std::string dir, CheckpointStoreOptions options)
    : dir_(std::move(dir)), options_(options) {
  if (options_.keep_last < 1)
    throw Error("checkpoints: keep_last must be >= 1, got " + std::to_string(options_.keep_last));
  core::make_directories(dir_);
  // A run killed inside save() leaves one of three things wrong, each mended here: the temporary
  // file of the write it was in, one step checkpoint more than keep_last (killed before pruning),
  // or a best.ckpt older than a better step checkpoint (killed before copying it).
  for (const auto& removed : core::remove_stale_temporaries(dir_))
    spdlog::info("removed {}, left by an interrupted write", removed);
  prune_step_checkpoints(dir_, options_.keep_last);
  if (std::filesystem::exists(best_path())) {
    try {
      best_metric_ = load_checkpoint(best_path()).metric;
    } catch (const Error& e) {
      spdlog::warn("{}; it will be replaced by the next best checkpoint", e.what());
    }
  }
  for (const auto& path : checkpoints()) {
    std::string bytes;
    double metric = std::numeric_limits<double>::quiet_NaN();
    try {
      bytes = core::read_file(path, "checkpoint");
      metric = decode_checkpoint(bytes, path).metric;
    } catch (const Error&) {
      continue;  // a corrupt step checkpoint is reported when it is resumed from, not here
    }
    if (!better(metric, best_metric_, options_.lower_is_better)) continue;
    spdlog::warn(
        "{} was older than {} (metric {:.4g}, better than {:.4g}): a save was interrupted; "
        "best.ckpt is now a copy of it",
        best_path(), path, metric, best_metric_);
    core::write_string_atomic(best_path(), bytes);
    best_metric_ = metric;
  }
}

std::string CheckpointStore::best_path() const {
  return (std::filesystem::path(dir_) / best_checkpoint_name()).string();
}

std::vector<std::string> CheckpointStore::checkpoints() const { return list_checkpoints(dir_); }

std::string step_checkpoint_name(int64_t step) {
  char name[48];
  std::snprintf(name, sizeof name, "step_%012lld.ckpt", static_cast<long long>(step));
  return name;
}

std::string best_checkpoint_name() { return "best.ckpt"; }

std::string CheckpointStore::save(const Checkpoint& checkpoint) {
  const std::string path =
      (std::filesystem::path(dir_) / step_checkpoint_name(checkpoint.step)).string();
  const std::string bytes = encode_checkpoint(checkpoint);
  core::write_string_atomic(path, bytes);
  if (better(checkpoint.metric, best_metric_, options_.lower_is_better)) {
    core::write_string_atomic(best_path(), bytes);
    best_metric_ = checkpoint.metric;
  }
  prune_step_checkpoints(dir_, options_.keep_last);
  return path;
}

LoadedCheckpoint load_latest_good(const std::string& dir, bool fall_back) {
  const auto paths = list_checkpoints(dir);
  LoadedCheckpoint loaded;
  for (auto it = paths.rbegin(); it != paths.rend(); ++it) {
    try {
      loaded.checkpoint = load_checkpoint(*it);
      loaded.path = *it;
      return loaded;
    } catch (const Error& e) {
      if (!fall_back) throw;
      spdlog::warn("{}; trying the previous checkpoint", e.what());
      loaded.rejected.push_back(e.what());
    }
  }
  if (paths.empty()) throw Error("no checkpoint (step_*.ckpt) in " + dir + " to resume from");
  throw Error("no loadable checkpoint in " + dir + ": all " + std::to_string(paths.size()) +
              " are truncated or corrupt (first: " + loaded.rejected.front() + ")");
}

}  // namespace mvpose::train
