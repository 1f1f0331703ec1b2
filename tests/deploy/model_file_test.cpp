#include "deploy/model_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "core/npy.h"
#include "deploy_fixture.h"

namespace mvpose::deploy {
namespace {

namespace fs = std::filesystem;
using namespace mvpose::testing;  // NOLINT: the fixtures and helpers of every deploy test

TEST(ModelFile, AnExportLoadsBackToTheCheckpointsModel) {
  const std::string dir = fresh_dir("export_roundtrip");
  write_untrained_checkpoint(tiny_training_config(), dir + "/model.ckpt");
  export_model(dir + "/model.ckpt", dir + "/model.pt");
  const LoadedModel from_checkpoint = load_model(dir + "/model.ckpt");
  const LoadedModel from_export = load_model(dir + "/model.pt");
  const auto a = from_checkpoint.model->named_parameters();
  const auto b = from_export.model->named_parameters();
  ASSERT_EQ(a.size(), b.size());
  for (const auto& item : a) EXPECT_TRUE(torch::equal(item.value(), b[item.key()])) << item.key();
  EXPECT_EQ(from_export.joints, from_checkpoint.joints);
  EXPECT_EQ(from_export.joints.size(), 17u);
  EXPECT_EQ(from_export.pipeline.input_size, 64);
  EXPECT_EQ(from_export.training_views, 3);
  EXPECT_EQ(from_export.config.get_int("model.backbone.depth"), 18);
  fs::remove_all(dir);
}

TEST(ModelFile, PythonTorchLoadReadsTheExportWithTorchvisionNames) {
  if (!python_available()) GTEST_SKIP() << kPython << " not found";
  const std::string dir = fresh_dir("export_python");
  // torchvision's own width, so that its resnet18 takes the backbone.
  write_untrained_checkpoint(tiny_training_config({"model.backbone.width=64"}),
                             dir + "/model.ckpt");
  export_model(dir + "/model.ckpt", dir + "/model.pt");
  // The lines README shows, then the backbone into torchvision's resnet18 (strict apart from the
  // classifier head, which the encoder does not have), and two tensors back as .npy.
  const std::string script = dir + "/read.py";
  std::ofstream(script) << "import sys, numpy, torch, torchvision\n"
                           "sd = torch.load(sys.argv[1])\n"
                           "import zlib\n"
                           "stored = int(sd.pop('mvpose.checksum'))\n"
                           "crc = 0\n"
                           "for k in sorted(sd):\n"
                           "    crc = zlib.crc32(k.encode() + b'\\0' + "
                           "sd[k].contiguous().numpy().tobytes(), crc)\n"
                           "assert crc == stored, (crc, stored)\n"
                           "meta = bytes(sd.pop('mvpose.meta').numpy()).decode()\n"
                           "assert 'format_version: 1' in meta, meta[:200]\n"
                           "assert 'RAnkle' in meta\n"
                           "backbone = {k[len('encoder.'):]: v for k, v in sd.items()\n"
                           "            if k.startswith('encoder.')}\n"
                           "net = torchvision.models.resnet18()\n"
                           "missing, unexpected = net.load_state_dict(backbone, strict=False)\n"
                           "assert sorted(missing) == ['fc.bias', 'fc.weight'], missing\n"
                           "assert not unexpected, unexpected\n"
                           "numpy.save(sys.argv[2], net.layer3[1].conv2.weight.detach().numpy())\n"
                           "print(len(sd))\n";
  const auto result = run_command(std::string(kPython) + " " + script + " " + dir + "/model.pt " +
                                  dir + "/layer3.npy");
  ASSERT_EQ(result.status, 0) << result.output;
  const LoadedModel model = load_model(dir + "/model.ckpt");
  const auto parameters = model.model->named_parameters();
  const auto layer3 = core::read_npy(dir + "/layer3.npy");
  const torch::Tensor expected = parameters["encoder.layer3.1.conv2.weight"].contiguous();
  ASSERT_EQ(layer3.shape, expected.sizes().vec());
  std::vector<float> values = layer3.as<float>();
  const torch::Tensor from_python =
      torch::from_blob(values.data(), expected.sizes(), torch::kFloat);
  EXPECT_TRUE(torch::equal(from_python, expected));
  // Every parameter and buffer is in the file (the metadata and checksum entries aside).
  const size_t entries =
      model.model->named_parameters().size() + model.model->named_buffers().size();
  EXPECT_NE(result.output.find(std::to_string(entries)), std::string::npos) << result.output;
  fs::remove_all(dir);
}

// One flipped bit in a weight is an error naming the file, not a model that predicts other
// numbers.
TEST(ModelFile, AFlippedBitInAnExportedWeightIsDetected) {
  const std::string dir = fresh_dir("export_bit_flip");
  write_untrained_checkpoint(tiny_training_config(), dir + "/model.ckpt");
  export_model(dir + "/model.ckpt", dir + "/model.pt");
  const LoadedModel model = load_model(dir + "/model.ckpt");
  const torch::Tensor weight =
      model.model->named_parameters()["encoder.layer3.1.conv2.weight"].contiguous();
  const std::string weight_bytes(static_cast<const char*>(weight.data_ptr()),
                                 weight.numel() * weight.element_size());
  std::string file = read_bytes(dir + "/model.pt");
  const auto at = file.find(weight_bytes.substr(0, 256));
  ASSERT_NE(at, std::string::npos) << "the weight's bytes are stored as they are";
  file[at + 101] ^= 0x40;  // an exponent bit of one float
  write_bytes(dir + "/flipped.pt", file);
  try {
    load_model(dir + "/flipped.pt");
    FAIL() << "a corrupt export loaded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("flipped.pt: corrupt export"), std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(load_model(dir + "/model.pt"));
  fs::remove_all(dir);
}

TEST(ModelFile, BadFilesAreReportedByName) {
  const std::string dir = fresh_dir("export_bad");
  write_untrained_checkpoint(tiny_training_config(), dir + "/model.ckpt");
  export_model(dir + "/model.ckpt", dir + "/model.pt");
  auto error_of = [](const std::function<void()>& f) -> std::string {
    try {
      f();
    } catch (const Error& e) {
      return e.what();
    }
    return "(no error)";
  };
  EXPECT_NE(error_of([&] { load_model(dir + "/absent.pt"); }).find("absent.pt"), std::string::npos);
  // Truncated export.
  fs::copy_file(dir + "/model.pt", dir + "/cut.pt");
  fs::resize_file(dir + "/cut.pt", fs::file_size(dir + "/cut.pt") / 2);
  EXPECT_NE(error_of([&] { load_model(dir + "/cut.pt"); }).find("cut.pt"), std::string::npos);
  // Truncated checkpoint.
  fs::copy_file(dir + "/model.ckpt", dir + "/cut.ckpt");
  fs::resize_file(dir + "/cut.ckpt", fs::file_size(dir + "/cut.ckpt") - 10);
  EXPECT_NE(error_of([&] { load_model(dir + "/cut.ckpt"); }).find("cut.ckpt"), std::string::npos);
  // Exporting something that is not a checkpoint.
  EXPECT_NE(error_of([&] {
              export_model(dir + "/model.pt", dir + "/again.pt");
            }).find("not a training checkpoint"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(dir + "/again.pt"));
  // Exporting over its own checkpoint.
  const std::string before = read_bytes(dir + "/model.ckpt");
  EXPECT_NE(error_of([&] {
              export_model(dir + "/model.ckpt", dir + "/model.ckpt");
            }).find("is the checkpoint itself"),
            std::string::npos);
  EXPECT_EQ(read_bytes(dir + "/model.ckpt"), before);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvpose::deploy
