// The device against broken and hostile peers (docs/SECURITY.md, "Hardening
// against broken and hostile peers"): each test reproduces one way a peer on
// loopback could break other clients or the device, with real sockets and a
// real in-process service, and checks that it no longer does.
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "depthcue/protocol/utf8.h"
#include "service_fixture.h"

namespace depthcue::testing {
namespace {

// Sends `req` and returns the raw RESPONSE message (other records skipped), so a
// test sees whether it parses instead of the fixture hiding it.
Status raw_response(RawClient& c, const v1::Request& req, std::uint64_t id, std::string* message) {
  v1::Request r = req;
  r.set_request_id(id);
  Status s = c.send(proto::MessageType::kRequest, r.SerializeAsString());
  if (!s.is_ok()) return s;
  for (int i = 0; i < 10000; ++i) {
    RawClient::Record rec;
    bool closed = false;
    s = c.read(&rec, milliseconds(10000), &closed);
    if (!s.is_ok()) return s;
    if (closed) return {StatusCode::kIoError, "closed before the response"};
    if (rec.header.type == proto::MessageType::kResponse) {
      *message = rec.message;
      return Status::ok();
    }
  }
  return {StatusCode::kTimeout, "no response"};
}

v1::Request get_info_request() {
  v1::Request r;
  r.mutable_get_info();
  return r;
}
v1::Request get_statistics_request() {
  v1::Request r;
  r.mutable_get_statistics();
  return r;
}

// --- Invalid UTF-8 ----------------------------------------------------------

TEST(Hardening, AConfigFileThatIsNotUtf8LeavesEveryResponseParseable) {
  TempDir dir;
  write_text(dir.file("config.json"), "\xff\xfe{\"not\": \"json\xc3\"}");
  ServiceConfig c;
  c.config_dir = dir.path();
  auto t = TestService::start(std::move(c));
  ASSERT_TRUE(t);
  auto client = RawClient::connect(t->port);
  ASSERT_TRUE(client);
  v1::HelloReply hr;
  ASSERT_TRUE(client->hello(&hr).is_ok());
  std::string msg;
  ASSERT_TRUE(raw_response(*client, get_info_request(), 1, &msg).is_ok());
  v1::Response resp;
  ASSERT_TRUE(resp.ParseFromString(msg)) << "GET_INFO response does not parse (" << msg.size() << " bytes)";
  EXPECT_TRUE(proto::is_valid_utf8(resp.get_info().config_origin()));
  EXPECT_NE(std::string::npos, resp.get_info().config_origin().find("unusable")) << resp.get_info().config_origin();
}

TEST(Hardening, AClientNameCutInsideACharacterLeavesStatisticsParseable) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto named = RawClient::connect(t->port);
  ASSERT_TRUE(named);
  v1::Hello h;
  h.set_protocol_major(proto::kProtocolMajor);
  h.set_protocol_minor(proto::kProtocolMinor);
  // 199 ASCII bytes and a 2-byte character: the device's 200-byte cut falls inside it.
  h.set_client_name(std::string(199, 'n') + "\xc3\xa9 and more");
  ASSERT_TRUE(named->send(proto::MessageType::kHello, h.SerializeAsString()).is_ok());
  named->start_heartbeats(milliseconds(100));

  auto other = RawClient::connect(t->port);
  ASSERT_TRUE(other);
  v1::HelloReply hr;
  ASSERT_TRUE(other->hello(&hr).is_ok());
  ASSERT_TRUE(eventually([&] { return t->svc->statistics().connections.size() == 2; }));
  std::string msg;
  ASSERT_TRUE(raw_response(*other, get_statistics_request(), 1, &msg).is_ok());
  v1::Response resp;
  ASSERT_TRUE(resp.ParseFromString(msg)) << "GET_STATISTICS response does not parse";
  bool found = false;
  for (const auto& conn : resp.get_statistics().statistics().connections())
    if (conn.client_name().rfind("nnn", 0) == 0) {
      found = true;
      EXPECT_EQ(std::string(199, 'n'), conn.client_name());
    }
  EXPECT_TRUE(found);
}

}  // namespace
}  // namespace depthcue::testing
