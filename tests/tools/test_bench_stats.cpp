// tools/bench/bench_stats.h: the timing summary, and json_escape held to
// nlohmann-json's own output (the library depthcue-bench and the libSGM driver
// cannot use on the GPU machine) on fixed cases and on random bytes.
#include <gtest/gtest.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "bench_stats.h"

namespace depthcue::bench {
namespace {

const std::string kReplacement = "\xEF\xBF\xBD";  // U+FFFD

// What nlohmann-json writes for `s` as a JSON string, quotes included.
std::string library_dump(const std::string& s) {
  return nlohmann::json(s).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string escaped_string(const std::string& s) { return "\"" + json_escape(s) + "\""; }

std::string rep(int n) {
  std::string r;
  for (int i = 0; i < n; ++i) r += kReplacement;
  return r;
}

TEST(Summarize, MedianAndNearestRankPercentiles) {
  const Timing none = summarize({});
  EXPECT_EQ(none.reps, 0);
  EXPECT_EQ(none.median_ms, 0.0);

  const Timing odd = summarize({3.0, 1.0, 2.0});
  EXPECT_EQ(odd.reps, 3);
  EXPECT_EQ(odd.median_ms, 2.0);
  EXPECT_EQ(odd.p10_ms, 1.0);  // rank round(0.2) = 0
  EXPECT_EQ(odd.p90_ms, 3.0);  // rank round(1.8) = 2

  const Timing even = summarize({4.0, 1.0, 3.0, 2.0});
  EXPECT_EQ(even.median_ms, 2.5);
  EXPECT_EQ(even.p10_ms, 1.0);  // rank round(0.3) = 0
  EXPECT_EQ(even.p90_ms, 4.0);  // rank round(2.7) = 3
}

TEST(JsonEscape, QuotesBackslashesAndControlCharacters) {
  EXPECT_EQ(json_escape(""), "");
  EXPECT_EQ(json_escape("plain ASCII ~"), "plain ASCII ~");
  EXPECT_EQ(json_escape("a\"b\\c/d"), "a\\\"b\\\\c/d");
  EXPECT_EQ(json_escape("\b\t\n\f\r"), "\\b\\t\\n\\f\\r");
  EXPECT_EQ(json_escape(std::string("x\0y", 3)), "x\\u0000y");
  EXPECT_EQ(json_escape("\x01\x0b\x1f"), "\\u0001\\u000b\\u001f");
  EXPECT_EQ(json_escape("\x7f"), "\x7f");  // DEL needs no escape in JSON
}

TEST(JsonEscape, KeepsWellFormedUtf8) {
  for (const std::string s : {"\xC2\x80", "\xC3\xA9t\xC3\xA9", "\xE2\x82\xAC", "\xED\x9F\xBF", "\xEE\x80\x80",
                              "\xEF\xBF\xBF", "\xF0\x90\x80\x80", "\xF0\x9F\x98\x80", "\xF4\x8F\xBF\xBF"})
    EXPECT_EQ(json_escape(s), s) << library_dump(s);
}

TEST(JsonEscape, ReplacesEachMaximalIllFormedSubsequenceOnce) {
  EXPECT_EQ(json_escape("\x80"), rep(1));               // a continuation byte alone
  EXPECT_EQ(json_escape("a\xBF" "b"), "a" + rep(1) + "b");
  EXPECT_EQ(json_escape("\xC0\xAF"), rep(2));           // overlong '/': C0 is never valid
  EXPECT_EQ(json_escape("\xC1\xBF"), rep(2));
  EXPECT_EQ(json_escape("\xE0\x80\xAF"), rep(3));       // overlong: E0 wants A0..BF next
  EXPECT_EQ(json_escape("\xED\xA0\x80"), rep(3));       // the surrogate U+D800
  EXPECT_EQ(json_escape("\xF4\x90\x80\x80"), rep(4));   // U+110000
  EXPECT_EQ(json_escape("\xF5\x80"), rep(2));
  EXPECT_EQ(json_escape("\xFF\xFE"), rep(2));
  EXPECT_EQ(json_escape("\xC3"), rep(1));               // truncated at the end
  EXPECT_EQ(json_escape("\xF0\x9F\x98"), rep(1));       // one U+FFFD for the whole prefix
  EXPECT_EQ(json_escape("\xE2\x82" "x"), rep(1) + "x");  // the byte that ends it is read again
  EXPECT_EQ(json_escape("\xE2\"\n"), rep(1) + "\\\"\\n");
  EXPECT_EQ(json_escape("\xF0\x9F\xC3\xA9"), rep(1) + "\xC3\xA9");
}

// Every string of one and of two bytes, exactly as the library writes it.
TEST(JsonEscape, EveryOneAndTwoByteStringMatchesNlohmannJson) {
  int mismatches = 0;
  for (int a = 0; a < 256; ++a) {
    const std::string one(1, static_cast<char>(a));
    if (escaped_string(one) != library_dump(one) && ++mismatches <= 5) ADD_FAILURE() << "byte " << a;
    for (int b = 0; b < 256; ++b) {
      const std::string two{static_cast<char>(a), static_cast<char>(b)};
      if (escaped_string(two) != library_dump(two) && ++mismatches <= 5) ADD_FAILURE() << "bytes " << a << " " << b;
    }
  }
  EXPECT_EQ(mismatches, 0);
}

// Random strings of up to 24 bytes, drawn mostly from the bytes where UTF-8 and
// JSON have rules (controls, quote, backslash, lead and continuation bytes and
// the range edges), and random code points encoded: the library's output, and
// the result parses as JSON back to the input wherever the input was valid UTF-8.
TEST(JsonEscape, RandomBytesMatchNlohmannJsonAndParse) {
  const std::vector<std::uint8_t> edges = {0x00, 0x08, 0x09, 0x0A, 0x0C, 0x0D, 0x1F, 0x20, 0x22, 0x2F, 0x5C, 0x7F,
                                           0x80, 0x8F, 0x90, 0x9F, 0xA0, 0xBF, 0xC0, 0xC1, 0xC2, 0xDF, 0xE0, 0xE1,
                                           0xEC, 0xED, 0xEE, 0xEF, 0xF0, 0xF1, 0xF3, 0xF4, 0xF5, 0xFE, 0xFF};
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> len_d(0, 24), pick(0, 9), byte_d(0, 255), cp_d(0, 0x10FFFF);
  std::uniform_int_distribution<std::size_t> edge_d(0, edges.size() - 1);
  const auto encode = [](std::uint32_t cp, std::string* out) {
    if (cp >= 0xD800 && cp <= 0xDFFF) cp = 0xFFFD;
    if (cp < 0x80) {
      *out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      *out += static_cast<char>(0xC0 | (cp >> 6));
      *out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      *out += static_cast<char>(0xE0 | (cp >> 12));
      *out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      *out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      *out += static_cast<char>(0xF0 | (cp >> 18));
      *out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
      *out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      *out += static_cast<char>(0x80 | (cp & 0x3F));
    }
  };
  int mismatches = 0, valid_inputs = 0, invalid_inputs = 0;
  for (int iter = 0; iter < 50000; ++iter) {
    std::string s;
    const int len = len_d(rng);
    while (static_cast<int>(s.size()) < len) {
      const int p = pick(rng);
      if (p < 5) s += static_cast<char>(edges[edge_d(rng)]);
      else if (p < 7) s += static_cast<char>(byte_d(rng));
      else encode(static_cast<std::uint32_t>(cp_d(rng)), &s);
    }
    const std::string mine = escaped_string(s);
    if (mine != library_dump(s) && ++mismatches <= 5)
      ADD_FAILURE() << "differs from nlohmann-json: " << nlohmann::json(s).dump(-1, ' ', true,
                                                                              nlohmann::json::error_handler_t::replace);
    // Strict parsing: the output is valid JSON and valid UTF-8 whatever the input.
    const nlohmann::json back = nlohmann::json::parse(mine, nullptr, false);
    ASSERT_FALSE(back.is_discarded()) << "not JSON: " << mine;
    ASSERT_TRUE(back.is_string());
    bool valid = true;
    try {
      (void)nlohmann::json(s).dump();  // strict: throws on ill-formed UTF-8
    } catch (const nlohmann::json::type_error&) {
      valid = false;
    }
    if (valid) {
      ++valid_inputs;
      EXPECT_EQ(back.get<std::string>(), s);
    } else {
      ++invalid_inputs;
      EXPECT_NE(back.get<std::string>().find(kReplacement), std::string::npos);
    }
  }
  EXPECT_EQ(mismatches, 0);
  // The draw reaches both kinds of input.
  EXPECT_GT(valid_inputs, 1000);
  EXPECT_GT(invalid_inputs, 1000);
}

}  // namespace
}  // namespace depthcue::bench
