// Text that crosses the protocol boundary: valid UTF-8 checks and repairs, and
// the repair of every string field of a message before it is sent.
#include "depthcue/protocol/utf8.h"

#include <gtest/gtest.h>

#include "depthcue/v1/control.pb.h"

namespace depthcue::protocol {
namespace {

TEST(Utf8, WellFormedTextIsKept) {
  EXPECT_TRUE(is_valid_utf8(""));
  EXPECT_TRUE(is_valid_utf8("plain ascii"));
  EXPECT_TRUE(is_valid_utf8("Stra\xc3\x9f" "e \xe2\x82\xac \xf0\x9f\x9a\x97"));
  EXPECT_EQ("Stra\xc3\x9f" "e", valid_utf8("Stra\xc3\x9f" "e"));
}

TEST(Utf8, MalformedSequencesAreRefusedAndRepaired) {
  EXPECT_FALSE(is_valid_utf8("\xff{\"a\": 1}"));   // not a lead byte
  EXPECT_FALSE(is_valid_utf8("a\xc3"));           // cut short
  EXPECT_FALSE(is_valid_utf8("\xc0\xaf"));        // overlong '/'
  EXPECT_FALSE(is_valid_utf8("\xed\xa0\x80"));    // a UTF-16 surrogate
  EXPECT_FALSE(is_valid_utf8("\xf4\x90\x80\x80"));  // above U+10FFFF
  EXPECT_EQ("?{\"a\": 1}", valid_utf8("\xff{\"a\": 1}"));
  EXPECT_EQ("a?", valid_utf8("a\xc3"));
  EXPECT_TRUE(is_valid_utf8(valid_utf8("\xc0\xaf\xed\xa0\x80\xf4\x90\x80\x80")));
}

TEST(Utf8, ACutNeverSplitsACharacter) {
  const std::string name = std::string(199, 'a') + "\xc3\xa9";  // 201 bytes, the last character 2 bytes
  const std::string cut = valid_utf8(name, 200);
  EXPECT_EQ(std::string(199, 'a'), cut);
  EXPECT_TRUE(is_valid_utf8(cut));
  EXPECT_EQ(name, valid_utf8(name, 201));
}

TEST(Utf8, EveryStringOfAMessageIsRepairedSoThePeerCanParseIt) {
  v1::Response r;
  r.set_request_id(7);
  r.mutable_result()->set_message("bad \xff byte");
  auto* info = r.mutable_get_info();
  info->set_config_origin("defaults (config.json is unusable: \xff\xfe)");
  info->mutable_identity()->set_name("cam\xc3");
  // Without the repair the receiving side refuses the whole message.
  {
    v1::Response parsed;
    EXPECT_FALSE(parsed.ParseFromString(r.SerializeAsString()));
  }
  v1::Response copy = r;
  EXPECT_EQ(3u, make_strings_valid_utf8(&copy));
  v1::Response parsed;
  ASSERT_TRUE(parsed.ParseFromString(serialize_for_peer(&r)));
  EXPECT_EQ(7u, parsed.request_id());
  EXPECT_EQ("defaults (config.json is unusable: ??)", parsed.get_info().config_origin());
  EXPECT_EQ("cam?", parsed.get_info().identity().name());
  EXPECT_EQ(0u, make_strings_valid_utf8(&parsed));  // nothing left to repair
}

TEST(Utf8, RepeatedAndNestedStringsAreRepaired) {
  v1::Response r;
  auto* stats = r.mutable_get_statistics()->mutable_statistics();
  stats->add_connections()->set_client_name("ok");
  stats->add_connections()->set_client_name(std::string(199, 'a') + "\xc3");
  v1::Response parsed;
  ASSERT_TRUE(parsed.ParseFromString(serialize_for_peer(&r)));
  ASSERT_EQ(2, parsed.get_statistics().statistics().connections_size());
  EXPECT_EQ("ok", parsed.get_statistics().statistics().connections(0).client_name());
  EXPECT_EQ(std::string(199, 'a') + "?", parsed.get_statistics().statistics().connections(1).client_name());
}

}  // namespace
}  // namespace depthcue::protocol
