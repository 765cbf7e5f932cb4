#include "io/properties.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace surfsup::io {
namespace {

TEST(Properties, ReadsTheFormatsSeparatorsAndComments) {
  const auto p = parse_properties(
      "# a comment\n"
      "! another\n"
      "\n"
      "name#1=Chair\n"
      "  width#1 = 45.5\n"
      "depth#1:50\n"
      "height#1 90\n"
      "empty#1=\n"
      "name#1=Armchair\n",
      "test");
  EXPECT_EQ(p.at("name#1"), "Armchair");  // a later key replaces an earlier one
  EXPECT_EQ(p.at("width#1"), "45.5");
  EXPECT_EQ(p.at("depth#1"), "50");
  EXPECT_EQ(p.at("height#1"), "90");
  EXPECT_EQ(p.at("empty#1"), "");
  EXPECT_EQ(p.size(), 5u);
}

TEST(Properties, JoinsContinuedLinesAndDecodesEscapes) {
  const auto p = parse_properties(
      "tags#2=Blend Swap, \\\n"
      "       Seat\r\n"
      "path=C\\:\\\\models\\\\a.obj\n"
      "odd\\=key=1\n"
      "latin=Fauteuil \xE9l\xE9gant\n"
      "unicode=\\u00e9t\\u00C9\n"
      "two\\\\\n"
      "next=2\n",
      "test");
  EXPECT_EQ(p.at("tags#2"), "Blend Swap, Seat");
  EXPECT_EQ(p.at("path"), "C:\\models\\a.obj");
  EXPECT_EQ(p.at("odd=key"), "1");
  EXPECT_EQ(p.at("latin"), "Fauteuil \xC3\xA9l\xC3\xA9gant");  // ISO 8859-1 in, UTF-8 out
  EXPECT_EQ(p.at("unicode"), "\xC3\xA9t\xC3\x89");
  EXPECT_EQ(p.at("two\\"), "");  // an even number of backslashes does not continue the line
  EXPECT_EQ(p.at("next"), "2");
}

TEST(Properties, NamesTheLineOfAMalformedEscape) {
  try {
    parse_properties("a=1\nb=\\u12G4\n", "catalogue.properties");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("catalogue.properties:2: malformed \\u escape"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace surfsup::io
