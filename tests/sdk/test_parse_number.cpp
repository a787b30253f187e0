// depthcue/parse_number.h: the whole string or nothing.
#include "depthcue/parse_number.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace depthcue {
namespace {

TEST(ParseInteger, TakesTheWholeStringOrNothing) {
  long long v = 7;
  EXPECT_TRUE(parse_integer("0", &v));
  EXPECT_EQ(v, 0);
  EXPECT_TRUE(parse_integer("-42", &v));
  EXPECT_EQ(v, -42);
  EXPECT_TRUE(parse_integer("+9223372036854775807", &v));
  EXPECT_EQ(v, 9223372036854775807LL);
  EXPECT_TRUE(parse_integer(" 5", &v));  // strtoll skips leading white space
  EXPECT_EQ(v, 5);
  v = 7;
  for (const char* bad : {"", " ", "5 ", "5x", "0x10", "1.5", "1e3", "--1", "9223372036854775808",
                          "-9223372036854775809"}) {
    EXPECT_FALSE(parse_integer(bad, &v)) << "'" << bad << "'";
    EXPECT_EQ(v, 7) << "'" << bad << "' changed the value";
  }
  EXPECT_FALSE(parse_integer(std::string("5\0", 2), &v));  // an embedded NUL is text after the number
}

TEST(ParseNumber, TakesTheWholeStringOrNothing) {
  double v = 7;
  EXPECT_TRUE(parse_number("2.5", &v));
  EXPECT_EQ(v, 2.5);
  EXPECT_TRUE(parse_number("-1e-3", &v));
  EXPECT_EQ(v, -1e-3);
  EXPECT_TRUE(parse_number("0x10", &v));  // strtod's hexadecimal form
  EXPECT_EQ(v, 16.0);
  EXPECT_TRUE(parse_number("inf", &v));
  EXPECT_TRUE(std::isinf(v));
  EXPECT_TRUE(parse_number("nan", &v));
  EXPECT_TRUE(std::isnan(v));
  v = 7;
  for (const char* bad : {"", " ", "1.5 ", "1.5x", "1,5", "e3", "1e999", "-1e999", "1e-999"}) {
    EXPECT_FALSE(parse_number(bad, &v)) << "'" << bad << "'";
    EXPECT_EQ(v, 7) << "'" << bad << "' changed the value";
  }
  EXPECT_FALSE(parse_number(std::string("1\0", 2), &v));
}

}  // namespace
}  // namespace depthcue
