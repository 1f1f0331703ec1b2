#include "core/tensor_file.h"

#include <caffe2/serialize/inline_container.h>
#include <caffe2/serialize/read_adapter_interface.h>
#include <torch/csrc/jit/serialization/import_read.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <vector>

#include "core/error.h"
#include "core/io.h"

namespace mvpose::core {
namespace {

// torch::pickle_load reads through LibTorch's VectorReader, which copies whatever range the zip
// reader asks for: a corrupt zip directory asks for ranges beyond the buffer, a heap overflow
// (found by fuzzing). This reader returns only the bytes that exist, which the zip reader then
// reports as an error.
class BoundedBytesReader final : public caffe2::serialize::ReadAdapterInterface {
 public:
  explicit BoundedBytesReader(const std::string& bytes) : bytes_(bytes) {}
  size_t size() const override { return bytes_.size(); }
  size_t read(uint64_t pos, void* buf, size_t n, const char* /*what*/) const override {
    if (pos >= bytes_.size()) return 0;
    const size_t available = static_cast<size_t>(std::min<uint64_t>(n, bytes_.size() - pos));
    std::memcpy(buf, bytes_.data() + pos, available);
    return available;
  }

 private:
  const std::string& bytes_;
};

// What torch::pickle_load does (the archive "data" of a torch.save zip file), through the reader
// above.
torch::IValue pickle_load_bounded(const std::string& bytes) {
  caffe2::serialize::PyTorchStreamReader reader(std::make_shared<BoundedBytesReader>(bytes));
  return torch::jit::readArchiveAndTensors("data", /*pickle_prefix=*/"", /*tensor_prefix=*/"",
                                           /*type_resolver=*/c10::nullopt,
                                           /*obj_loader=*/c10::nullopt, /*device=*/c10::nullopt,
                                           reader);
}

}  // namespace

std::map<std::string, torch::Tensor> read_tensor_dict(const std::string& path) {
  const std::string bytes = read_file(path, "tensor file");
  torch::IValue loaded;
  try {
    loaded = pickle_load_bounded(bytes);
  } catch (const c10::Error& e) {
    throw Error(path + ": not a dict saved by torch.save in the zip format (" +
                e.what_without_backtrace() + ")");
  }
  if (!loaded.isGenericDict())
    throw Error(path + ": expected a dict of name -> tensor, got " + loaded.tagKind());
  std::map<std::string, torch::Tensor> entries;
  for (const auto& item : loaded.toGenericDict()) {
    if (!item.key().isString() || !item.value().isTensor())
      throw Error(path + ": expected a dict of name -> tensor; an entry is " +
                  item.key().tagKind() + " -> " + item.value().tagKind());
    entries[item.key().toStringRef()] = item.value().toTensor();
  }
  return entries;
}

std::string first_problems(const std::vector<std::string>& problems, size_t shown) {
  std::string list;
  for (size_t i = 0; i < problems.size() && i < shown; ++i) list += (i ? "; " : "") + problems[i];
  if (problems.size() > shown) list += "; and " + std::to_string(problems.size() - shown) + " more";
  return list;
}

std::map<std::string, torch::Tensor> read_tensor_dict(const std::string& path,
                                                      const std::string& hint) {
  try {
    return read_tensor_dict(path);
  } catch (const Error& e) {
    throw Error(std::string(e.what()) + "; " + hint);
  }
}

}  // namespace mvpose::core
