#include "core/config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "../test_support.h"
#include "core/error.h"

namespace mvpose::core {
namespace {

using mvpose::testing::error_of;

Schema example_schema() {
  Schema schema;
  schema.add_string("device", "auto", "auto|cpu|cuda|cuda:N")
      .add_int("train.epochs", 20, "epochs of stage 1")
      .add_float("train.lr", 2.5e-2, "learning rate")
      .add_bool("train.augment", true, "rotation augmentation")
      .add_string("model.fusion", "canonical", "fusion module", {"baseline", "fusion", "canonical"})
      .add_int_list("data.cameras", {1, 3, 5, 7}, "cameras used")
      .add_float_list("data.mean", {0.485, 0.456, 0.406}, "ImageNet mean");
  return schema;
}

std::string write_temp(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "mvpose_config_test";
  std::filesystem::create_directories(dir);
  const auto path = (dir / name).string();
  std::ofstream(path) << text;
  return path;
}

TEST(Config, DefaultsFromSchema) {
  const auto config = Config::resolve(example_schema());
  EXPECT_EQ(config.get_int("train.epochs"), 20);
  EXPECT_DOUBLE_EQ(config.get_float("train.lr"), 2.5e-2);
  EXPECT_EQ(config.get_string("model.fusion"), "canonical");
  EXPECT_EQ(config.get_int_list("data.cameras"), (std::vector<int64_t>{1, 3, 5, 7}));
}

TEST(Config, FileThenOverridesInThatOrder) {
  const auto file =
      write_temp("a.yaml", "train:\n  epochs: 5\n  lr: 0.1\nmodel:\n  fusion: baseline\n");
  const auto config =
      Config::resolve(example_schema(), file, {"train.lr=0.5", "data.cameras=[2,4]"});
  EXPECT_EQ(config.get_int("train.epochs"), 5);
  EXPECT_DOUBLE_EQ(config.get_float("train.lr"), 0.5);
  EXPECT_EQ(config.get_string("model.fusion"), "baseline");
  EXPECT_EQ(config.get_int_list("data.cameras"), (std::vector<int64_t>{2, 4}));
}

TEST(Config, BaseFilesAreMergedFirst) {
  write_temp("base.yaml", "train:\n  epochs: 7\n  lr: 0.3\n");
  const auto child = write_temp("child.yaml", "_base_: base.yaml\ntrain:\n  lr: 0.2\n");
  const auto config = Config::resolve(example_schema(), child);
  EXPECT_EQ(config.get_int("train.epochs"), 7);
  EXPECT_DOUBLE_EQ(config.get_float("train.lr"), 0.2);
}

TEST(Config, UnknownKeyNamesFileLineAndNearestKey) {
  const auto file = write_temp("typo.yaml", "train:\n  epochs: 5\n  epohcs: 6\n");
  const auto message = error_of([&] { Config::resolve(example_schema(), file); });
  EXPECT_NE(message.find("typo.yaml:3"), std::string::npos) << message;
  EXPECT_NE(message.find("train.epohcs"), std::string::npos) << message;
  EXPECT_NE(message.find("did you mean 'train.epochs'"), std::string::npos) << message;
}

TEST(Config, WrongTypeIsAnErrorWithTheKeyPath) {
  const auto message =
      error_of([&] { Config::resolve(example_schema(), "", {"train.epochs=1.5"}); });
  EXPECT_NE(message.find("train.epochs"), std::string::npos) << message;
  EXPECT_NE(message.find("expects int"), std::string::npos) << message;
  const auto list = error_of([&] { Config::resolve(example_schema(), "", {"data.cameras=abc"}); });
  EXPECT_NE(list.find("key 'data.cameras' expects list of int"), std::string::npos) << list;
  const auto flag =
      error_of([&] { Config::resolve(example_schema(), "", {"train.augment=maybe"}); });
  EXPECT_NE(flag.find("key 'train.augment' expects bool"), std::string::npos) << flag;
}

TEST(Config, ChoicesAreEnforced) {
  const auto message =
      error_of([&] { Config::resolve(example_schema(), "", {"model.fusion=late"}); });
  EXPECT_NE(message.find("baseline|fusion|canonical"), std::string::npos) << message;
}

TEST(Config, MalformedOverrideAndMissingFile) {
  const auto malformed = error_of([&] { Config::resolve(example_schema(), "", {"train.epochs"}); });
  EXPECT_NE(malformed.find("override 'train.epochs': expected key.sub=value"), std::string::npos)
      << malformed;
  EXPECT_NE(
      error_of([&] { Config::resolve(example_schema(), "/nonexistent/x.yaml"); }).find("not found"),
      std::string::npos);
}

TEST(Config, AKeyGivenTwiceNamesTheLine) {
  const auto file = write_temp("twice.yaml", "train:\n  epochs: 5\n  lr: 0.1\n  epochs: 6\n");
  const auto message = error_of([&] { Config::resolve(example_schema(), file); });
  EXPECT_NE(message.find("twice.yaml:4: key 'train.epochs' is given twice"), std::string::npos)
      << message;
}

TEST(Config, AMissingBaseNamesTheFileThatRefersToIt) {
  const auto child = write_temp("orphan.yaml", "train:\n  lr: 0.2\n_base_: [gone.yaml]\n");
  const auto message = error_of([&] { Config::resolve(example_schema(), child); });
  EXPECT_NE(message.find("orphan.yaml:3: _base_ 'gone.yaml' not found"), std::string::npos)
      << message;
  const auto scalar = write_temp("orphan2.yaml", "_base_: gone.yaml\n");
  const auto scalar_message = error_of([&] { Config::resolve(example_schema(), scalar); });
  EXPECT_NE(scalar_message.find("orphan2.yaml:1: _base_ 'gone.yaml'"), std::string::npos)
      << scalar_message;
}

TEST(Config, AFileThatDoesNotParseIsAnErrorNamingItsLine) {
  // The flow sequence is still open when the file ends, after its second line.
  const auto path = write_temp("unclosed.yaml", "train:\n  epochs: [unclosed\n");
  const auto message = error_of([&] { Config::resolve(example_schema(), path); });
  EXPECT_NE(message.find(path + ":3: not valid YAML: "), std::string::npos) << message;
}

TEST(Config, AFolderIsNotAConfigFile) {
  const auto dir = std::filesystem::temp_directory_path() / "mvpose_config_test" / "a_folder";
  std::filesystem::create_directories(dir);
  const auto message = error_of([&] { Config::resolve(example_schema(), dir.string()); });
  EXPECT_NE(message.find("is a folder"), std::string::npos) << message;
}

TEST(Config, PrintedConfigResolvesToTheSameValues) {
  const auto config =
      Config::resolve(example_schema(), "", {"train.epochs=3", "data.mean=[0.1,0.2,0.3]"});
  const auto path = write_temp("printed.yaml", config.to_yaml());
  const auto again = Config::resolve(example_schema(), path);
  EXPECT_EQ(again.get_int("train.epochs"), 3);
  EXPECT_EQ(again.get_float_list("data.mean"), (std::vector<double>{0.1, 0.2, 0.3}));
  EXPECT_EQ(again.to_yaml(), config.to_yaml());
}

// train.rate is an old name of train.lr: read wherever a key is, never written; one source giving
// both names different values is refused with both places named.
Schema schema_with_alias() {
  Schema schema = example_schema();
  schema.add_alias("train.rate", "train.lr");
  return schema;
}

TEST(Config, AnOldNameSetsItsOptionFromAFileTextOrOverride) {
  const auto file = write_temp("old.yaml", "train:\n  rate: 0.125\n");
  EXPECT_DOUBLE_EQ(Config::resolve(schema_with_alias(), file).get_float("train.lr"), 0.125);
  EXPECT_DOUBLE_EQ(
      Config::resolve(schema_with_alias(), "", {"train.rate=0.25"}).get_float("train.lr"), 0.25);
  const auto saved = Config::from_yaml_text(schema_with_alias(), "train:\n  rate: 0.5\n", "saved");
  EXPECT_DOUBLE_EQ(saved.get_float("train.lr"), 0.5);
  EXPECT_EQ(saved.to_yaml(false).find("rate:"), std::string::npos)
      << "an old name is never written";
  EXPECT_NE(saved.to_yaml(false).find("lr: 0.5"), std::string::npos);
  // Both names agreeing in one file is fine; a later source overrides either.
  const auto both = write_temp("both.yaml", "train:\n  rate: 0.125\n  lr: 0.125\n");
  EXPECT_DOUBLE_EQ(
      Config::resolve(schema_with_alias(), both, {"train.lr=0.75"}).get_float("train.lr"), 0.75);
  write_temp("old_base.yaml", "train:\n  rate: 0.125\n");
  const auto child = write_temp("new_child.yaml", "_base_: old_base.yaml\ntrain:\n  lr: 0.5\n");
  EXPECT_DOUBLE_EQ(Config::resolve(schema_with_alias(), child).get_float("train.lr"), 0.5);
}

TEST(Config, TwoNamesOfOneOptionDisagreeingInOneSourceAreAnError) {
  const auto file = write_temp("disagree.yaml", "train:\n  lr: 0.125\n  rate: 0.5\n");
  const std::string message = error_of([&] { Config::resolve(schema_with_alias(), file); });
  EXPECT_NE(message.find(file + ":3: key 'train.rate' is '0.5'"), std::string::npos) << message;
  EXPECT_NE(message.find(file + ":2: key 'train.lr' is '0.125'"), std::string::npos) << message;
  EXPECT_NE(message.find("'train.rate' is an old name of 'train.lr'"), std::string::npos)
      << message;
  EXPECT_NE(error_of([] {
              Config::from_yaml_text(schema_with_alias(), "train: {rate: 1, lr: 2}", "saved");
            }).find("old name"),
            std::string::npos);
  EXPECT_THROW(schema_with_alias().add_alias("train.rate", "train.epochs"), Error);
  EXPECT_THROW(Schema().add_alias("a", "missing"), Error);
}

// A key added later: a saved config without it meant what the version that wrote it did, a
// user's config without it gets the default, and a saved config naming it keeps its value.
TEST(Config, ASavedConfigWithoutALaterKeyTakesItsSavedDefault) {
  Schema schema = example_schema();
  schema.add_saved_default("model.fusion", "baseline");
  EXPECT_EQ(Config::resolve(schema).get_string("model.fusion"), "canonical");
  const auto file = write_temp("user.yaml", "train:\n  epochs: 3\n");
  EXPECT_EQ(Config::resolve(schema, file).get_string("model.fusion"), "canonical");
  EXPECT_EQ(
      Config::from_yaml_text(schema, "train:\n  epochs: 3\n", "saved").get_string("model.fusion"),
      "baseline");
  EXPECT_EQ(Config::from_yaml_text(schema, "model:\n  fusion: fusion\n", "saved")
                .get_string("model.fusion"),
            "fusion");
  EXPECT_EQ(Config::from_yaml_text(schema, "{}", "saved", {"model.fusion=canonical"})
                .get_string("model.fusion"),
            "canonical");
  // What this version writes names every key, so it reads back as it was.
  const auto written = Config::resolve(schema).to_yaml(false);
  EXPECT_EQ(Config::from_yaml_text(schema, written, "saved").get_string("model.fusion"),
            "canonical");
  EXPECT_THROW(schema.add_saved_default("model.fusion", "other"), Error);
  EXPECT_THROW(schema.add_saved_default("train.epochs", "3"), Error);
  EXPECT_THROW(schema.add_saved_default("missing", "x"), Error);
}

TEST(Override, SplitsAtTheFirstEqualsSign) {
  const Override parsed = Override::parse("val.subjects=[S9, S11]=x");
  EXPECT_EQ(parsed.key, "val.subjects");
  EXPECT_EQ(parsed.value, "[S9, S11]=x");
  EXPECT_EQ(Override::parse("train.seed=").value, "");
  EXPECT_NE(error_of([] { Override::parse("=3"); }).find("expected key.sub=value"),
            std::string::npos);
  EXPECT_NE(error_of([] { Override::parse("train.seed"); }).find("'train.seed'"),
            std::string::npos);
}

}  // namespace
}  // namespace mvpose::core
