#include "core/options.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "../test_support.h"
#include "core/error.h"

namespace mvpose::core {
namespace {

using mvpose::testing::error_of;

enum class Shape { kCircle, kSquare };
constexpr EnumName<Shape> kShapeNames[] = {{Shape::kCircle, "circle"}, {Shape::kSquare, "square"}};
constexpr const auto& enum_names(Shape) { return kShapeNames; }

struct Inner {
  double scale = 0.5;
  Shape shape = Shape::kSquare;

  template <typename Binder>
  void bind(Binder& b) {
    b("scale", scale, "a scale");
    b("shape", shape, "a shape");
  }
  void check() const {
    ++checks;
    if (!(scale > 0)) throw Error("scale must be positive");
  }
  static inline int checks = 0;
};

struct Outer {
  bool flag = true;
  int small = 7;
  int64_t big = int64_t{1} << 40;
  uint64_t seed = 3;
  std::string name = "x";
  std::string mode = "fast";
  std::vector<int64_t> ints = {1, 2};
  std::vector<double> floats = {0.25};
  std::vector<std::string> words = {"a", "b"};
  Inner inner;
  // Set by code, not a key: reading keeps the value it is given.
  int unbound = 0;

  template <typename Binder>
  void bind(Binder& b) {
    b("flag", flag, "a flag");
    b("small", small, "an int");
    b("big", big, "an int64");
    b("seed", seed, "a seed");
    b("name", name, "any string");
    b("mode", mode, "a string with choices", {"fast", "slow"});
    b("ints", ints, "ints");
    b("floats", floats, "floats");
    b("words", words, "words");
    b.section("inner", inner);
  }
  void check() const {
    if (small < 0) throw Error("small must be >= 0");
    check_options(inner, "inner");
  }
};

Schema outer_schema() {
  Schema schema;
  declare_options<Outer>(schema, "top");
  return schema;
}

TEST(Options, TheSchemaTakesEveryDefaultFromTheStruct) {
  const Schema schema = outer_schema();
  std::vector<std::string> paths;
  for (const auto& option : schema.options()) paths.push_back(option.path);
  EXPECT_EQ(paths, (std::vector<std::string>{"top.flag", "top.small", "top.big", "top.seed",
                                             "top.name", "top.mode", "top.ints", "top.floats",
                                             "top.words", "top.inner.scale", "top.inner.shape"}));
  const Config config = Config::resolve(schema);
  const Outer defaults;
  EXPECT_EQ(config.get_bool("top.flag"), defaults.flag);
  EXPECT_EQ(config.get_int("top.small"), defaults.small);
  EXPECT_EQ(config.get_int("top.big"), defaults.big);
  EXPECT_EQ(config.get_int("top.seed"), 3);
  EXPECT_EQ(config.get_string("top.mode"), "fast");
  EXPECT_EQ(config.get_int_list("top.ints"), defaults.ints);
  EXPECT_EQ(config.get_string_list("top.words"), defaults.words);
  EXPECT_DOUBLE_EQ(config.get_float("top.inner.scale"), 0.5);
  EXPECT_EQ(config.get_string("top.inner.shape"), "square");
  EXPECT_EQ(schema.find("top.inner.shape")->choices,
            (std::vector<std::string>{"circle", "square"}));
  EXPECT_EQ(schema.find("top.mode")->choices, (std::vector<std::string>{"fast", "slow"}));
  EXPECT_EQ(schema.find("top.small")->doc, "an int");
}

TEST(Options, ReadingFillsEveryBoundFieldAndLeavesTheOthers) {
  const Config config =
      Config::resolve(outer_schema(), "",
                      {"top.flag=false", "top.small=-0", "top.big=123456789012", "top.seed=9",
                       "top.name=y", "top.mode=slow", "top.ints=[5]", "top.floats=[1.5, 2]",
                       "top.words=[c]", "top.inner.scale=2", "top.inner.shape=circle"});
  Outer start;
  start.unbound = 42;
  const Outer read = read_options(config, "top", start);
  EXPECT_FALSE(read.flag);
  EXPECT_EQ(read.small, 0);
  EXPECT_EQ(read.big, 123456789012);
  EXPECT_EQ(read.seed, 9u);
  EXPECT_EQ(read.name, "y");
  EXPECT_EQ(read.mode, "slow");
  EXPECT_EQ(read.ints, (std::vector<int64_t>{5}));
  EXPECT_EQ(read.floats, (std::vector<double>{1.5, 2.0}));
  EXPECT_EQ(read.words, (std::vector<std::string>{"c"}));
  EXPECT_DOUBLE_EQ(read.inner.scale, 2.0);
  EXPECT_EQ(read.inner.shape, Shape::kCircle);
  EXPECT_EQ(read.unbound, 42);
}

TEST(Options, ChecksAndRangesNameTheFullKey) {
  const auto error_with = [](const std::string& override_text) {
    return error_of(
        [&] { read_options<Outer>(Config::resolve(outer_schema(), "", {override_text}), "top"); });
  };
  EXPECT_EQ(error_with("top.small=-1"), "top.small must be >= 0");
  EXPECT_EQ(error_with("top.inner.scale=0"), "top.inner.scale must be positive");
  EXPECT_EQ(error_with("top.seed=-2"), "top.seed must be >= 0, got -2");
  EXPECT_EQ(error_with("top.small=" + std::to_string(int64_t{1} << 33)),
            "top.small must fit in 32 bits, got 8589934592");
  EXPECT_NE(error_with("top.inner.shape=triangle").find("circle|square"), std::string::npos);
  EXPECT_NE(error_with("top.mode=medium").find("fast|slow"), std::string::npos);
}

TEST(Options, ASectionIsCheckedOnceByItsEnclosingStruct) {
  const Config config = Config::resolve(outer_schema());
  Inner::checks = 0;
  read_options<Outer>(config, "top");
  EXPECT_EQ(Inner::checks, 1);
  Inner::checks = 0;
  Outer{}.check();  // built in code: the same checks
  EXPECT_EQ(Inner::checks, 1);
}

TEST(Options, CheckOptionsPrefixesTheSectionAndAnEmptyPrefixNothing) {
  Inner bad;
  bad.scale = -1;
  EXPECT_EQ(error_of([&] { check_options(bad, "model.inner"); }),
            "model.inner.scale must be positive");
  EXPECT_EQ(error_of([&] { check_options(bad, ""); }), "scale must be positive");
  EXPECT_EQ(option_path("", "a.b"), "a.b");
  EXPECT_EQ(option_path("x", "a.b"), "x.a.b");
}

TEST(Options, DeclaredDefaultsCanBeOtherThanTheStructs) {
  Outer defaults;
  defaults.small = 11;
  Schema schema;
  declare_options(schema, "", defaults);
  EXPECT_EQ(Config::resolve(schema).get_int("small"), 11);
  EXPECT_EQ(read_options<Outer>(Config::resolve(schema)).small, 11);
}

}  // namespace
}  // namespace mvpose::core
