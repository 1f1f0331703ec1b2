#include "train/distributed.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <string>

#include "core/clock.h"
#include "core/error.h"

#ifdef USE_C10D_GLOO
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#endif

namespace mvpose::train {
namespace {

// The integer value of an environment variable, or `fallback` when unset.
int environment_int(const char* name, int fallback, int min, int max) {
  const char* text = std::getenv(name);
  if (!text || !*text) return fallback;
  char* end = nullptr;
  const long value = std::strtol(text, &end, 10);
  if (*end != '\0' || value < min || value > max)
    throw Error(fmt::format("environment variable {}='{}': expected an integer in [{}, {}]", name,
                            text, min, max));
  return static_cast<int>(value);
}

std::string host_name() {
  char name[256] = {};
  if (::gethostname(name, sizeof(name) - 1) != 0) return "unknown host";
  return name;
}

}  // namespace

World world_from_environment() {
  World world;
  world.size = environment_int("WORLD_SIZE", 1, 1, 1 << 20);
  if (world.size == 1) return world;
  const auto require = [](const char* name) {
    if (!std::getenv(name))
      throw Error(fmt::format(
          "WORLD_SIZE is set, so this is a process of a data-parallel run, but {} is not: set "
          "RANK, LOCAL_RANK, LOCAL_WORLD_SIZE, MASTER_ADDR and MASTER_PORT as well (mvpose "
          "train --nproc N sets them)",
          name));
  };
  for (const char* name : {"RANK", "MASTER_ADDR", "MASTER_PORT"}) require(name);
  world.rank = environment_int("RANK", 0, 0, world.size - 1);
  world.local_size = environment_int("LOCAL_WORLD_SIZE", 1, 1, world.size);
  world.local_rank = environment_int("LOCAL_RANK", 0, 0, world.local_size - 1);
  world.master_addr = std::getenv("MASTER_ADDR");
  world.master_port = environment_int("MASTER_PORT", 0, 1, 65535);
  return world;
}

#ifdef USE_C10D_GLOO

bool distributed_available() { return true; }

struct ProcessGroup::State {
  World world;
  std::chrono::seconds timeout{0};
  c10::intrusive_ptr<c10d::TCPStore> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> gloo;
};

struct ProcessGroup::Pending {
  c10::intrusive_ptr<c10d::Work> work;
};

namespace {

bool is_loopback(const std::string& address) {
  return address == "localhost" || address.rfind("127.", 0) == 0 || address == "::1";
}

// The ranks whose arrival keys are missing from the store.
std::string missing_ranks(c10d::Store& store, int size) {
  std::string missing;
  int count = 0;
  for (int rank = 0; rank < size; ++rank) {
    if (store.check({"mvpose/arrived/" + std::to_string(rank)})) continue;
    missing += (count++ ? ", " : "") + std::to_string(rank);
  }
  return fmt::format("{} of {} process(es) never arrived: rank(s) {}", count, size, missing);
}

}  // namespace

std::shared_ptr<ProcessGroup> ProcessGroup::join(const World& world, std::chrono::seconds timeout) {
  auto state = std::make_unique<State>();
  state->world = world;
  state->timeout = timeout;
  const std::string where = fmt::format("{}:{}", world.master_addr, world.master_port);
  c10d::TCPStoreOptions store_options;
  store_options.port = static_cast<uint16_t>(world.master_port);
  store_options.isServer = world.rank == 0;
  store_options.numWorkers = static_cast<size_t>(world.size);
  store_options.waitWorkers = false;
  store_options.timeout = timeout;
  try {
    state->store = c10::make_intrusive<c10d::TCPStore>(world.master_addr, store_options);
  } catch (const std::exception& e) {
    throw Error(fmt::format(
        "rank {}: could not {} the rendezvous at {} within {} s (rank 0 serves it; is it "
        "running, and is MASTER_ADDR:MASTER_PORT its address?): {}",
        world.rank, world.rank == 0 ? "serve" : "reach", where, timeout.count(), e.what()));
  }
  const std::string arrived = "mvpose/arrived/" + std::to_string(world.rank);
  const std::string host = host_name();
  state->store->set(arrived, std::vector<uint8_t>(host.begin(), host.end()));
  std::vector<std::string> everyone;
  for (int rank = 0; rank < world.size; ++rank)
    everyone.push_back("mvpose/arrived/" + std::to_string(rank));
  try {
    state->store->wait(everyone, timeout);
  } catch (const std::exception&) {
    throw Error(fmt::format("rank {}: the rendezvous at {} timed out after {} s: {}", world.rank,
                            where, timeout.count(), missing_ranks(*state->store, world.size)));
  }
  auto options = c10d::ProcessGroupGloo::Options::create();
  options->timeout = timeout;
  if (const char* interface = std::getenv("GLOO_SOCKET_IFNAME"))
    options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(interface));
  else if (is_loopback(world.master_addr))
    options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
  else
    options->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
  try {
    state->gloo = c10::make_intrusive<c10d::ProcessGroupGloo>(
        c10::make_intrusive<c10d::PrefixStore>("gloo", state->store), world.rank, world.size,
        options);
  } catch (const std::exception& e) {
    throw Error(fmt::format("rank {}: connecting to the other {} process(es) failed: {}",
                            world.rank, world.size - 1, e.what()));
  }
  spdlog::debug("rank {} of {} joined at {}", world.rank, world.size, where);
  return std::shared_ptr<ProcessGroup>(new ProcessGroup(std::move(state)));
}

ProcessGroup::ProcessGroup(std::unique_ptr<State> state) : state_(std::move(state)) {}
ProcessGroup::~ProcessGroup() = default;

int ProcessGroup::rank() const { return state_->world.rank; }
int ProcessGroup::size() const { return state_->world.size; }

std::shared_ptr<ProcessGroup::Pending> ProcessGroup::start_sum(torch::Tensor tensor) const {
  std::vector<torch::Tensor> tensors{std::move(tensor)};
  auto pending = std::make_shared<Pending>();
  try {
    pending->work = state_->gloo->allreduce(tensors);
  } catch (const std::exception& e) {
    throw Error(fmt::format("rank {}: an all-reduce with the other processes failed: {}", rank(),
                            e.what()));
  }
  return pending;
}

void ProcessGroup::wait(Pending& pending) {
  try {
    pending.work->wait();
  } catch (const std::exception& e) {
    throw Error(std::string("an all-reduce with the other processes failed (a process died or "
                            "timed out): ") +
                e.what());
  }
}

void ProcessGroup::sum(std::vector<torch::Tensor>& tensors) const {
  if (tensors.empty()) return;
  // One all-reduce for all of them: c10d's list form reduces the list's tensors into one.
  std::vector<torch::Tensor> flat;
  for (const auto& t : tensors) flat.push_back(t.reshape(-1));
  torch::Tensor packed = tensors.size() == 1 ? flat[0].contiguous().clone() : torch::cat(flat);
  auto pending = start_sum(packed);
  wait(*pending);
  int64_t offset = 0;
  for (auto& t : tensors) {
    const int64_t n = t.numel();
    t = packed.narrow(0, offset, n).view(t.sizes());
    offset += n;
  }
}

void ProcessGroup::broadcast(std::vector<torch::Tensor>& tensors) const {
  for (auto& tensor : tensors) {
    std::vector<torch::Tensor> one{tensor};
    try {
      state_->gloo->broadcast(one)->wait();
    } catch (const std::exception& e) {
      throw Error(fmt::format("rank {}: a broadcast from rank 0 failed: {}", rank(), e.what()));
    }
  }
}

#else  // no c10d Gloo in this build

bool distributed_available() { return false; }

struct ProcessGroup::State {};
struct ProcessGroup::Pending {};

std::shared_ptr<ProcessGroup> ProcessGroup::join(const World&, std::chrono::seconds) {
  throw Error(
      "this mvpose was built without c10d's Gloo process group (install libgloo-dev and build "
      "again): data-parallel training is not available");
}
ProcessGroup::ProcessGroup(std::unique_ptr<State> state) : state_(std::move(state)) {}
ProcessGroup::~ProcessGroup() = default;
int ProcessGroup::rank() const { return 0; }
int ProcessGroup::size() const { return 1; }
std::shared_ptr<ProcessGroup::Pending> ProcessGroup::start_sum(torch::Tensor) const {
  return nullptr;
}
void ProcessGroup::wait(Pending&) {}
void ProcessGroup::sum(std::vector<torch::Tensor>&) const {}
void ProcessGroup::broadcast(std::vector<torch::Tensor>&) const {}

#endif

struct GradientSync::Bucket {
  std::vector<size_t> members;
  torch::Tensor flat;
  size_t waiting = 0;
  std::shared_ptr<ProcessGroup::Pending> pending;
};

GradientSync::GradientSync(std::vector<torch::Tensor> parameters,
                           std::shared_ptr<const ProcessGroup> group, int64_t bucket_bytes)
    : group_(std::move(group)) {
  for (auto& p : parameters)
    if (p.requires_grad()) parameters_.push_back(p);
  const size_t n = parameters_.size();
  bucket_of_.resize(n);
  offset_of_.resize(n);
  ready_.assign(n, false);
  // The backward pass produces the last layers' gradients first.
  int64_t bucket_numel = 0, bucket_bytes_so_far = 0;
  for (size_t k = n; k-- > 0;) {
    const torch::Tensor& p = parameters_[k];
    const bool fits = !buckets_.empty() && bucket_bytes_so_far < bucket_bytes &&
                      buckets_.back().flat.scalar_type() == p.scalar_type() &&
                      buckets_.back().flat.device() == p.device();
    if (!fits) {
      if (!buckets_.empty())
        buckets_.back().flat = torch::zeros({bucket_numel}, buckets_.back().flat.options());
      buckets_.emplace_back();
      buckets_.back().flat = torch::empty({0}, p.options());
      bucket_numel = 0;
      bucket_bytes_so_far = 0;
    }
    Bucket& bucket = buckets_.back();
    bucket.members.push_back(k);
    bucket_of_[k] = buckets_.size() - 1;
    offset_of_[k] = bucket_numel;
    bucket_numel += p.numel();
    bucket_bytes_so_far += p.numel() * static_cast<int64_t>(p.element_size());
  }
  if (!buckets_.empty())
    buckets_.back().flat = torch::zeros({bucket_numel}, buckets_.back().flat.options());
  for (auto& bucket : buckets_) bucket.waiting = bucket.members.size();
  for (size_t k = 0; k < n; ++k)
    hooks_.push_back(parameters_[k].register_hook(
        [this, k](const torch::Tensor& gradient) { gradient_ready(k, gradient); }));
}

GradientSync::~GradientSync() {
  for (size_t k = 0; k < hooks_.size(); ++k) parameters_[k].remove_hook(hooks_[k]);
}

size_t GradientSync::buckets() const { return buckets_.size(); }

void GradientSync::gradient_ready(size_t k, const torch::Tensor& gradient) {
  Bucket& bucket = buckets_[bucket_of_[k]];
  if (ready_[k] || bucket.pending)
    throw Error("GradientSync: a parameter's gradient arrived twice in one backward pass");
  bucket.flat.narrow(0, offset_of_[k], parameters_[k].numel()).copy_(gradient.reshape(-1));
  ready_[k] = true;
  if (--bucket.waiting == 0) start(bucket);
}

void GradientSync::start(Bucket& bucket) { bucket.pending = group_->start_sum(bucket.flat); }

void GradientSync::finish() {
  // Parameters the loss did not reach (on every rank alike: the replicas run the same graph).
  for (auto& bucket : buckets_) {
    if (bucket.pending) continue;
    for (size_t k : bucket.members)
      if (!ready_[k]) bucket.flat.narrow(0, offset_of_[k], parameters_[k].numel()).zero_();
    start(bucket);
  }
  const double start_wait = core::now_seconds();
  for (auto& bucket : buckets_) ProcessGroup::wait(*bucket.pending);
  wait_seconds_ += core::now_seconds() - start_wait;
  torch::NoGradGuard no_grad;
  for (size_t k = 0; k < parameters_.size(); ++k) {
    torch::Tensor& p = parameters_[k];
    const Bucket& bucket = buckets_[bucket_of_[k]];
    const torch::Tensor summed = bucket.flat.narrow(0, offset_of_[k], p.numel()).view(p.sizes());
    if (p.grad().defined())
      p.mutable_grad().copy_(summed);
    else
      p.mutable_grad() = summed.clone();
  }
  for (auto& bucket : buckets_) {
    bucket.pending.reset();
    bucket.waiting = bucket.members.size();
  }
  ready_.assign(ready_.size(), false);
}

double GradientSync::take_wait_seconds() {
  const double seconds = wait_seconds_;
  wait_seconds_ = 0.0;
  return seconds;
}

void broadcast_weights(torch::nn::Module& module, const ProcessGroup& group) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> tensors;
  for (const auto& p : module.parameters()) tensors.push_back(p);
  for (const auto& b : module.buffers()) tensors.push_back(b);
  // In place: broadcast writes into the tensors themselves.
  group.broadcast(tensors);
}

}  // namespace mvpose::train
