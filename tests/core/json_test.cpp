#include "core/json.h"

#include <gtest/gtest.h>

#include <cmath>

#include "../test_support.h"
#include "core/error.h"

namespace mvpose::core {
namespace {

TEST(JsonWriter, WritesNestedDocumentsOnOneLine) {
  JsonWriter json(0);
  json.begin_object()
      .key("a")
      .value(1)
      .key("b")
      .begin_array()
      .value(0.5)
      .value("x")
      .value(true)
      .null()
      .end_array()
      .key("c")
      .begin_object()
      .end_object()
      .end_object();
  EXPECT_EQ(json.str(), R"({"a":1,"b":[0.5,"x",true,null],"c":{}})");
}

TEST(JsonWriter, NonFiniteNumbersBecomeNullAndNumbersRoundTrip) {
  JsonWriter json(0);
  json.begin_array().value(std::nan("")).value(-INFINITY).value(0.1).value(1.0 / 3.0).end_array();
  EXPECT_EQ(json.str(), "[null,null,0.1,0.33333333333333331]");
}

TEST(JsonWriter, EscapesStrings) {
  EXPECT_EQ(json_quote("a\"b\\c\nd\x01"), R"("a\"b\\c\nd\u0001")");
}

TEST(JsonWriter, MisuseIsAnError) {
  JsonWriter a;
  a.begin_object();
  EXPECT_THROW(a.value(1), Error);
  EXPECT_THROW(a.str(), Error);
  JsonWriter b;
  EXPECT_THROW(b.key("x"), Error);
  EXPECT_THROW(b.end_array(), Error);
}

TEST(JsonWriter, PrettyOutputIsReadByPython) {
  if (!testing::python_available()) GTEST_SKIP() << testing::kPython << " not found";
  JsonWriter json;
  json.begin_object().key("name").value("tab\there").key("values").begin_array().value(int64_t{3});
  json.value(2.5).end_array().key("empty").begin_array().end_array().end_object();
  const auto path = testing::empty_temp_dir("mvpose_core_test", "json_python") + "/a.json";
  testing::write_bytes(path, json.str());
  const auto result =
      testing::run_command(std::string(testing::kPython) + " -c \"import json; d=json.load(open('" +
                           path + "')); print(repr(d['name']), d['values'], d['empty'])\"");
  EXPECT_EQ(result.status, 0) << result.output;
  EXPECT_EQ(result.output, "'tab\\there' [3, 2.5] []\n");
}

}  // namespace
}  // namespace mvpose::core
