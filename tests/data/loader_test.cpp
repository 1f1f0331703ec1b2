#include "data/loader.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "../test_support.h"
#include "core/error.h"
#include "core/options.h"
#include "data/fixture.h"

namespace mvpose::data {
namespace {

namespace fs = std::filesystem;

std::shared_ptr<const Dataset> fixture_dataset(const std::string& name, int frames) {
  const std::string root = (fs::temp_directory_path() / name).string();
  fs::remove_all(root);
  FixtureOptions fixture;
  fixture.frames = frames;
  fixture.width = 96;
  fixture.height = 80;
  write_fixture_dataset(root, fixture);
  DatasetOptions o;
  o.root = root;
  return make_dataset(o);
}

std::vector<Batch> epoch(Loader* loader, int e) {
  std::vector<Batch> batches;
  loader->start_epoch(e);
  Batch batch;
  while (loader->next(&batch)) batches.push_back(batch);
  return batches;
}

// Batches of `batch_size` from `workers` threads, in a new order every epoch or in the
// dataset's.
LoaderOptions batches_of(int batch_size, int workers, bool shuffled) {
  LoaderOptions o;
  o.batch_size = batch_size;
  o.workers = workers;
  o.shuffle = shuffled;
  return o;
}

// Crops of `size` px, not augmented.
Pipeline crops_of(int size) {
  PipelineOptions p;
  p.input_size = size;
  return Pipeline(p);
}

PipelineOptions small_augmented() {
  PipelineOptions p;
  p.input_size = 32;
  p.augment = true;
  return p;
}

TEST(Loader, SameSeedSameBatchesForAnyWorkerCount) {
  const auto dataset = fixture_dataset("mvpose_loader_test", 7);
  LoaderOptions o;
  o.batch_size = 3;
  o.seed = 42;
  o.workers = 0;
  Loader serial(dataset, Pipeline(small_augmented()), o);
  o.workers = 3;
  o.prefetch = 2;
  Loader threaded(dataset, Pipeline(small_augmented()), o);
  for (int e = 0; e < 2; ++e) {
    const auto a = epoch(&serial, e), b = epoch(&threaded, e);
    ASSERT_EQ(a.size(), 3u);  // 3 + 3 + 1
    ASSERT_EQ(b.size(), a.size());
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_TRUE(torch::equal(a[i].images, b[i].images));
      EXPECT_TRUE(torch::equal(a[i].proj, b[i].proj));
      EXPECT_TRUE(torch::equal(a[i].joints_2d, b[i].joints_2d));
      for (size_t k = 0; k < a[i].ids.size(); ++k) EXPECT_EQ(a[i].ids[k].frame, b[i].ids[k].frame);
    }
  }
  const auto batches = epoch(&serial, 0);
  const Batch& first = batches[0];
  EXPECT_EQ(first.images.sizes(), (torch::IntArrayRef{3, 4, 3, 32, 32}));
  EXPECT_EQ(first.proj.sizes(), (torch::IntArrayRef{3, 4, 3, 4}));
  EXPECT_EQ(first.joints_2d.sizes(), (torch::IntArrayRef{3, 4, 17, 2}));
  EXPECT_EQ(first.joints_3d.sizes(), (torch::IntArrayRef{3, 17, 3}));
  EXPECT_EQ(first.valid.sizes(), (torch::IntArrayRef{3, 4}));
}

TEST(Loader, EveryEpochVisitsEverySampleOnceInANewOrder) {
  const auto dataset = fixture_dataset("mvpose_loader_order_test", 9);
  LoaderOptions o = batches_of(2, 2, /*shuffled=*/true);
  o.seed = 5;
  Loader loader(dataset, crops_of(16), o);
  std::vector<std::vector<int>> orders;
  for (int e = 0; e < 3; ++e) {
    std::vector<int> frames;
    for (const auto& batch : epoch(&loader, e))
      for (const auto& id : batch.ids) frames.push_back(id.frame);
    EXPECT_EQ(std::set<int>(frames.begin(), frames.end()).size(), 9u);
    EXPECT_EQ(frames.size(), 9u);
    orders.push_back(frames);
  }
  EXPECT_NE(orders[0], orders[1]);
  EXPECT_NE(orders[1], orders[2]);
}

// A data-parallel evaluation: the process of image shard 1 of 2 loads the images of batches 1
// and 3, and every batch's labels and cameras, as the whole loader does.
TEST(Loader, AnImageShardLoadsItsOwnBatchesImagesAndEveryBatchsLabels) {
  const auto dataset = fixture_dataset("mvpose_loader_image_shard_test", 7);
  LoaderOptions o = batches_of(2, 0, /*shuffled=*/false);
  Loader whole(dataset, crops_of(32), o);
  o.image_shard_index = 1;
  o.image_shard_count = 2;
  o.workers = 2;
  Loader shard(dataset, crops_of(32), o);
  const auto all = epoch(&whole, 0), part = epoch(&shard, 0);
  ASSERT_EQ(all.size(), 4u);  // 2 + 2 + 2 + 1
  ASSERT_EQ(part.size(), all.size());
  for (size_t i = 0; i < all.size(); ++i) {
    SCOPED_TRACE("batch " + std::to_string(i));
    EXPECT_TRUE(torch::equal(all[i].proj, part[i].proj));
    EXPECT_TRUE(torch::equal(all[i].joints_2d, part[i].joints_2d));
    EXPECT_TRUE(torch::equal(all[i].joints_3d, part[i].joints_3d));
    EXPECT_TRUE(torch::equal(all[i].valid, part[i].valid));
    ASSERT_EQ(all[i].images.sizes(), part[i].images.sizes());
    EXPECT_GT(all[i].images.abs().max().item<float>(), 0.1f);
    if (i % 2 == 1)
      EXPECT_TRUE(torch::equal(all[i].images, part[i].images));
    else
      EXPECT_EQ(part[i].images.abs().max().item<float>(), 0.0f);
  }
  o.image_shard_index = 2;
  EXPECT_THROW((Loader{dataset, crops_of(32), o}), Error);
}

TEST(Loader, BadSampleIsAnErrorOrASkipThatIsCounted) {
  const auto dataset = fixture_dataset("mvpose_loader_bad_test", 4);
  const RawSample raw = dataset->get(2);
  std::ofstream(raw.views[1].image_path, std::ios::trunc) << "garbage, not a JPEG";
  LoaderOptions o = batches_of(2, 2, /*shuffled=*/false);
  {
    Loader loader(dataset, crops_of(16), o);
    try {
      epoch(&loader, 0);
      FAIL() << "no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(raw.views[1].image_path + ": not a decodable image"),
                std::string::npos)
          << e.what();
    }
  }
  o.skip_bad_samples = true;
  Loader loader(dataset, crops_of(16), o);
  size_t samples = 0;
  for (const auto& batch : epoch(&loader, 0)) samples += batch.ids.size();
  EXPECT_EQ(samples, 3u);
  EXPECT_EQ(loader.skipped(), 1u);
  EXPECT_NE(loader.first_skip_message().find("not a decodable image"), std::string::npos);
}

// Each epoch's warning names that epoch's first bad sample, not one an earlier epoch met.
TEST(Loader, AnEpochsSkipWarningNamesItsOwnFirstBadSample) {
  const auto dataset = fixture_dataset("mvpose_loader_epoch_skips_test", 4);
  const std::string first = dataset->get(2).views[1].image_path,
                    second = dataset->get(3).views[1].image_path;
  const std::string good = testing::read_bytes(first);
  LoaderOptions o = batches_of(2, 2, /*shuffled=*/false);
  o.skip_bad_samples = true;
  Loader loader(dataset, crops_of(16), o);
  testing::CapturedLog log;
  testing::write_bytes(first, "garbage, not a JPEG");
  epoch(&loader, 0);
  testing::write_bytes(first, good);
  testing::write_bytes(second, "garbage, not a JPEG");
  epoch(&loader, 1);
  const std::string text = log.text();
  const size_t epoch1 = text.find("epoch 1: skipped 1 bad sample(s); first: ");
  ASSERT_NE(epoch1, std::string::npos) << text;
  EXPECT_NE(text.find(second, epoch1), std::string::npos) << text;
  EXPECT_EQ(text.find(first, epoch1), std::string::npos) << text;
  EXPECT_EQ(loader.skipped(), 2u);
}

// With the decoded images kept in memory, the batches are the same bits as read from the files,
// and from the second epoch on no image file is read: the files can be gone.
TEST(Loader, AnImageCacheGivesTheSameBatchesAndReadsEachImageFileOnce) {
  const auto dataset = fixture_dataset("mvpose_loader_image_cache_test", 7);
  LoaderOptions o = batches_of(3, 2, /*shuffled=*/true);
  o.seed = 11;
  Loader from_files(dataset, Pipeline(small_augmented()), o);
  const auto expected_first = epoch(&from_files, 0), expected_second = epoch(&from_files, 1);
  o.image_cache_mb = 1;  // 28 images of 96 x 80, 0.6 MiB
  Loader cached(dataset, Pipeline(small_augmented()), o);
  const auto first = epoch(&cached, 0);
  size_t removed = 0;
  for (const auto& entry : fs::recursive_directory_iterator(fs::temp_directory_path() /
                                                            "mvpose_loader_image_cache_test"))
    if (entry.path().extension() == ".jpg") removed += fs::remove(entry.path());
  ASSERT_EQ(removed, 28u);
  const auto second = epoch(&cached, 1);
  const auto expect_same = [](const std::vector<Batch>& got, const std::vector<Batch>& want) {
    ASSERT_EQ(got.size(), want.size());
    for (size_t i = 0; i < got.size(); ++i) {
      EXPECT_TRUE(torch::equal(got[i].images, want[i].images)) << "batch " << i;
      EXPECT_TRUE(torch::equal(got[i].proj, want[i].proj)) << "batch " << i;
    }
  };
  expect_same(first, expected_first);
  expect_same(second, expected_second);
  // And without the cache the same second epoch needs the files.
  o.image_cache_mb = 0;
  Loader without(dataset, Pipeline(small_augmented()), o);
  without.start_epoch(1);
  Batch batch;
  EXPECT_THROW(without.next(&batch), Error);
}

TEST(Loader, OptionsComeFromTheConfig) {
  core::Schema schema;
  core::declare_options<data::LoaderOptions>(schema, "data");
  const auto o = core::read_options<data::LoaderOptions>(
      core::Config::resolve(schema, "", {"data.workers=7", "data.skip_bad_samples=true"}), "data");
  EXPECT_EQ(o.workers, 7);
  EXPECT_TRUE(o.skip_bad_samples);
  EXPECT_EQ(o.batch_size, 8);
  EXPECT_THROW(core::read_options<data::LoaderOptions>(
                   core::Config::resolve(schema, "", {"data.workers=-1"}), "data"),
               Error);
}

}  // namespace
}  // namespace mvpose::data
