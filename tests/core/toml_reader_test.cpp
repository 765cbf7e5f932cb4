// TomlReader: typed access with messages that name file:line:column and the key path.
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/toml_reader.h"

namespace surfsup {
namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(TomlReader, ReadsTypedValuesAndDefaults) {
  toml::table t = parse_toml("a = 1\nb = 2.5\nc = \"x\"\nd = true\ne = [1, 2.0, 3]\n[s]\nf = 4\n", "t.toml");
  TomlReader r(t, "t.toml", "");
  EXPECT_EQ(r.integer("a"), 1);
  EXPECT_DOUBLE_EQ(r.number("a"), 1.0);  // integers are numbers
  EXPECT_DOUBLE_EQ(r.number("b"), 2.5);
  EXPECT_EQ(r.string("c"), "x");
  EXPECT_TRUE(r.boolean("d"));
  EXPECT_EQ(r.numbers("e", 3), (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(r.sub("s").integer("f"), 4);
  EXPECT_DOUBLE_EQ(r.number_or("missing", 7.0), 7.0);
  EXPECT_EQ(r.sub("s").key_path("f"), "s.f");
}

TEST(TomlReader, ErrorsNameLocationAndKey) {
  toml::table t = parse_toml("a = \"one\"\n[s]\nb = 1.5\nc = [1, \"x\"]\n", "t.toml");
  TomlReader r(t, "t.toml", "");
  EXPECT_EQ(error_of([&] { r.integer("a"); }), "t.toml:1:5: a: expected an integer, got string");
  EXPECT_EQ(error_of([&] { r.sub("s").integer("b"); }), "t.toml:3:5: s.b: expected an integer, got number");
  EXPECT_NE(error_of([&] { r.sub("s").numbers("c"); }).find("s.c: element 1 is a string"), std::string::npos);
  EXPECT_NE(error_of([&] { r.number("zzz"); }).find("missing key 'zzz'"), std::string::npos);
  EXPECT_NE(error_of([&] { r.sub("s").check_range("b", 1.5, 0, 1); }).find("t.toml:3:5: s.b: value 1.5 is outside"),
            std::string::npos);
  EXPECT_EQ(error_of([&] { r.sub("s").allow_only({"b"}); }), "t.toml:4:1: s: unknown key 'c' (allowed: b)");
}

TEST(TomlReader, SyntaxErrorsCarryLineAndColumn) {
  EXPECT_EQ(error_of([] { parse_toml("x = 1\ny = [1,\n", "bad.toml"); }).rfind("bad.toml:", 0), 0u);
  EXPECT_NE(error_of([] { read_toml_file("/nonexistent/a.toml"); }).find("/nonexistent/a.toml: no such file"),
            std::string::npos);
}

}  // namespace
}  // namespace surfsup
