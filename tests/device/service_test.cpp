// The device service over real loopback sockets: handshake and versions,
// configuration changes and refusals, bad bytes, slow and vanishing clients,
// control priority, idle timeout, camera lost and back.
#include <atomic>
#include <fstream>
#include <map>
#include <sys/socket.h>

#include "service_fixture.h"

namespace depthcue::testing {
namespace {

using protocol::MessageType;

// A connected client after its handshake; it sends heartbeats (as every real
// client does) unless `quiet`.
std::unique_ptr<RawClient> ready_client(TestService& t, v1::HelloReply* reply = nullptr, int rcvbuf = 0,
                                        bool quiet = false) {
  auto c = RawClient::connect(t.port, rcvbuf);
  if (!c) return nullptr;
  v1::HelloReply r;
  Status s = c->hello(&r);
  EXPECT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(v1::RESULT_CODE_OK, r.result().code()) << r.result().message();
  if (reply) *reply = r;
  if (!quiet) c->start_heartbeats(milliseconds(std::max<std::uint32_t>(r.heartbeat_interval_ms(), 50)));
  return c;
}

std::uint64_t generation_of(RawClient& c) {
  v1::Request r;
  r.mutable_get_config();
  v1::Response resp;
  EXPECT_TRUE(c.request(r, &resp).is_ok());
  return resp.get_config().generation();
}

// --- handshake ---------------------------------------------------------------

TEST(Service, HandshakeDescribesTheDevice) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  v1::HelloReply reply;
  auto c = ready_client(*t, &reply);
  ASSERT_TRUE(c);
  EXPECT_EQ(protocol::kProtocolMajor, reply.protocol_major());
  EXPECT_EQ("depthcue-sim", reply.identity().model());
  EXPECT_FALSE(reply.identity().serial().empty());
  EXPECT_EQ(protocol::kSoftwareVersion, reply.identity().firmware_version());
  EXPECT_GT(reply.capabilities().max_message_bytes(), 0u);
  EXPECT_GT(reply.heartbeat_interval_ms(), 0u);
  EXPECT_GT(reply.idle_timeout_ms(), reply.heartbeat_interval_ms());
  v1::Request req;
  req.mutable_get_info();
  v1::Response resp;
  ASSERT_TRUE(c->request(req, &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_OK, resp.result().code());
  EXPECT_TRUE(resp.get_info().source_is_test());
  EXPECT_EQ(160u, resp.get_info().width_px());
  EXPECT_TRUE(resp.get_info().camera_from_source());
}

// HELLO.sdk_version: the device shows each client's in its statistics, cut to
// kMaxSdkVersionBytes on a character boundary; a client that sends none (older
// than the field) shows none.
TEST(Service, TheClientsSdkVersionIsShownCutOnACharacterBoundary) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto older = RawClient::connect(t->port);
  v1::HelloReply reply;
  ASSERT_TRUE(older->hello(&reply).is_ok());  // no sdk_version
  auto c = RawClient::connect(t->port);
  v1::Hello h;
  h.set_protocol_major(protocol::kProtocolMajor);
  h.set_protocol_minor(protocol::kProtocolMinor);
  h.set_client_name("long version");
  // 63 bytes, then a 2-byte character across the 64-byte limit, then more.
  h.set_sdk_version(std::string(63, '7') + "\xc3\xa9" + std::string(100, '8'));
  ASSERT_TRUE(c->send(protocol::MessageType::kHello, h.SerializeAsString()).is_ok());
  RawClient::Record r;
  bool closed = false;
  ASSERT_TRUE(c->read(&r, milliseconds(5000), &closed).is_ok());
  ASSERT_FALSE(closed);
  ASSERT_EQ(protocol::MessageType::kHelloReply, r.header.type);
  v1::Request req;
  req.mutable_get_statistics();
  v1::Response resp;
  ASSERT_TRUE(c->request(req, &resp).is_ok());
  std::map<std::string, std::string> versions;
  for (const auto& conn : resp.get_statistics().statistics().connections())
    versions[conn.client_name()] = conn.sdk_version();
  ASSERT_EQ(1u, versions.count("long version"));
  EXPECT_EQ(std::string(63, '7'), versions["long version"]);
  ASSERT_EQ(1u, versions.count("raw test client"));
  EXPECT_EQ("", versions["raw test client"]);
  static_assert(device::kMaxSdkVersionBytes == 64, "the test's 64-byte limit");
}

TEST(Service, ANewerClientMinorIsAccepted) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto c = RawClient::connect(t->port);
  v1::HelloReply reply;
  ASSERT_TRUE(c->hello(&reply, protocol::kProtocolMajor, protocol::kProtocolMinor + 5).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_OK, reply.result().code());
  EXPECT_EQ(protocol::kProtocolMinor, reply.protocol_minor());  // the device says what it speaks
  v1::Request req;
  req.mutable_get_config();
  v1::Response resp;
  ASSERT_TRUE(c->request(req, &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_OK, resp.result().code());
}

TEST(Service, AnUnknownMajorIsRefusedWithAClearReason) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto c = RawClient::connect(t->port);
  v1::HelloReply reply;
  ASSERT_TRUE(c->hello(&reply, protocol::kProtocolMajor + 1, 0).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_VERSION_MISMATCH, reply.result().code());
  EXPECT_NE(std::string::npos, reply.result().message().find("protocol version 2.0 is not supported")) << reply.result().message();
  EXPECT_NE(std::string::npos, reply.result().message().find("1.0")) << reply.result().message();
  protocol::Result reason;
  bool ended = false;
  ASSERT_TRUE(c->wait_goodbye(&reason, &ended).is_ok());
  EXPECT_EQ(protocol::ResultCode::kVersionMismatch, reason.code);
  EXPECT_TRUE(ended);
  // The device still serves others.
  EXPECT_TRUE(ready_client(*t));
}

TEST(Service, TheFirstRecordMustBeHello) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto c = RawClient::connect(t->port);
  v1::Request req;
  req.mutable_get_info();
  ASSERT_TRUE(c->send(MessageType::kRequest, req.SerializeAsString()).is_ok());
  protocol::Result reason;
  bool ended = false;
  ASSERT_TRUE(c->wait_goodbye(&reason, &ended).is_ok());
  EXPECT_EQ(protocol::ResultCode::kFailedPrecondition, reason.code);
  EXPECT_NE(std::string::npos, reason.message.find("HELLO")) << reason.message;
  EXPECT_TRUE(ended);
}

// --- configuration -------------------------------------------------------------

TEST(Service, SetFocusThenFramesCarryTheNewGenerationAndADifferentImage) {
  auto t = TestService::start();  // a still pattern: only the configuration changes the image
  ASSERT_TRUE(t);
  auto c = ready_client(*t);
  v1::Response resp;
  ASSERT_TRUE(c->request(subscribe_request(protocol::StreamKind::kEnhanced, protocol::Codec::kRaw, 4), &resp).is_ok());
  ASSERT_EQ(v1::RESULT_CODE_OK, resp.result().code()) << resp.result().message();
  v1::FrameHeader before;
  std::vector<std::uint8_t> before_px;
  ASSERT_TRUE(read_frame(*c, &before, &before_px).is_ok());
  for (int i = 0; i < 300 && before.plain(); ++i) ASSERT_TRUE(read_frame(*c, &before, &before_px).is_ok());
  ASSERT_FALSE(before.plain()) << "no enhanced frame";
  // Focus on the near box (24 px of disparity) instead of 5 m (10 px here).
  ASSERT_TRUE(c->request(set_request({"focus.mode=disparity", "focus.disparity_px=24"}), &resp).is_ok());
  ASSERT_EQ(v1::RESULT_CODE_OK, resp.result().code()) << resp.result().message();
  const std::uint64_t gen = resp.set_config().generation();
  EXPECT_EQ(before.config_generation() + 1, gen);
  EXPECT_EQ(2, resp.set_config().changed_paths_size());
  // Frames already in flight keep the old generation; within a few frames the new one comes.
  v1::FrameHeader after;
  std::vector<std::uint8_t> after_px;
  int frames = 0;
  do {
    ASSERT_TRUE(read_frame(*c, &after, &after_px).is_ok());
    ASSERT_LE(++frames, 20) << "no frame of generation " << gen;
  } while (after.config_generation() < gen);
  EXPECT_EQ(gen, after.config_generation());
  ASSERT_EQ(before_px.size(), after_px.size());
  EXPECT_NE(before_px, after_px) << "the focus change did not change the image";
  EXPECT_GT(after.output_sequence(), before.output_sequence());
}

TEST(Service, InvalidValuesAreRefusedNamingTheFieldAndTheStreamGoesOn) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto c = ready_client(*t);
  v1::Response resp;
  ASSERT_TRUE(c->request(subscribe_request(protocol::StreamKind::kEnhanced, protocol::Codec::kRaw, 4), &resp).is_ok());
  v1::Request get;
  get.mutable_get_config();
  ASSERT_TRUE(c->request(get, &resp).is_ok());
  const std::string config_before = resp.get_config().config().SerializeAsString();
  const std::uint64_t gen_before = resp.get_config().generation();
  struct Case {
    std::vector<std::string> set;
    std::string field;
    v1::ResultCode code;
  } cases[] = {
      {{"focus.distance_m=nan"}, "focus.distance_m", v1::RESULT_CODE_INVALID_ARGUMENT},
      {{"dof.aperture_mm=-1"}, "dof.aperture_mm", v1::RESULT_CODE_INVALID_ARGUMENT},
      {{"decomposition.levels=0"}, "decomposition.levels", v1::RESULT_CODE_INVALID_ARGUMENT},
      {{"decomposition.levels=99"}, "decomposition.levels", v1::RESULT_CODE_INVALID_ARGUMENT},
      {{"sparkle.enabled=on"}, "sparkle.enabled", v1::RESULT_CODE_INVALID_ARGUMENT},  // unknown effect
      // One good value and one bad: nothing of it is applied.
      {{"focus.distance_m=3", "desat.xi=0"}, "desat.xi", v1::RESULT_CODE_INVALID_ARGUMENT},
      // A source without... this build has no matcher.
      {{"stereo.source=matcher"}, "stereo.source", v1::RESULT_CODE_UNAVAILABLE},
  };
  for (const auto& k : cases) {
    ASSERT_TRUE(c->request(set_request(k.set), &resp).is_ok());
    EXPECT_EQ(k.code, resp.result().code()) << k.field;
    EXPECT_EQ(k.field, resp.result().field());
    EXPECT_NE(std::string::npos, resp.result().message().find(k.field)) << resp.result().message();
    EXPECT_FALSE(resp.has_set_config());
  }
  // An empty mask.
  v1::Request empty;
  empty.mutable_set_config();
  ASSERT_TRUE(c->request(empty, &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_INVALID_ARGUMENT, resp.result().code());
  EXPECT_EQ("set_config.update_mask", resp.result().field());
  // Nothing changed, and frames keep coming.
  ASSERT_TRUE(c->request(get, &resp).is_ok());
  EXPECT_EQ(config_before, resp.get_config().config().SerializeAsString());
  EXPECT_EQ(gen_before, resp.get_config().generation());
  v1::FrameHeader h;
  std::vector<std::uint8_t> px;
  ASSERT_TRUE(read_frame(*c, &h, &px).is_ok());
  EXPECT_EQ(gen_before, h.config_generation());
}

TEST(Service, ConditionalSetsCatchAConcurrentChange) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto a = ready_client(*t);
  auto b = ready_client(*t);
  const std::uint64_t read_gen = generation_of(*a);
  v1::Response resp;
  ASSERT_TRUE(b->request(set_request({"focus.distance_m=7"}), &resp).is_ok());  // the other technician
  ASSERT_EQ(v1::RESULT_CODE_OK, resp.result().code());
  ASSERT_TRUE(a->request(set_request({"focus.distance_m=2"}, &read_gen), &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_GENERATION_MISMATCH, resp.result().code());
  EXPECT_NE(std::string::npos, resp.result().message().find(std::to_string(read_gen))) << resp.result().message();
  v1::Request get;
  get.mutable_get_config();
  ASSERT_TRUE(a->request(get, &resp).is_ok());
  EXPECT_FLOAT_EQ(7.0f, resp.get_config().config().focus().distance_m());  // b's change stands
  const std::uint64_t now = resp.get_config().generation();
  ASSERT_TRUE(a->request(set_request({"focus.distance_m=2"}, &now), &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_OK, resp.result().code());
  EXPECT_EQ(now + 1, resp.set_config().generation());
}

TEST(Service, ASetThatChangesNothingKeepsTheGeneration) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto c = ready_client(*t);
  const std::uint64_t g0 = generation_of(*c);
  v1::Response resp;
  std::string now;
  ASSERT_TRUE(protocol::get_value_text(t->svc->config().current()->config, "focus.distance_m", &now).is_ok());
  ASSERT_TRUE(c->request(set_request({"focus.distance_m=" + now}), &resp).is_ok());  // the value it has
  EXPECT_EQ(v1::RESULT_CODE_OK, resp.result().code());
  EXPECT_EQ(g0, resp.set_config().generation());
  EXPECT_EQ(0, resp.set_config().changed_paths_size());
}

TEST(Service, ConfigChangesAreEventsForEveryClient) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto a = ready_client(*t);
  auto b = ready_client(*t);
  v1::Response resp;
  ASSERT_TRUE(a->request(set_request({"usm.rho_l_per_px=3"}), &resp).is_ok());
  ASSERT_EQ(v1::RESULT_CODE_OK, resp.result().code());
  bool seen = false;
  for (int i = 0; i < 50 && !seen; ++i) {
    RawClient::Record r;
    bool closed = false;
    ASSERT_TRUE(b->read(&r, milliseconds(5000), &closed).is_ok());
    ASSERT_FALSE(closed);
    if (r.header.type != MessageType::kEvent) continue;
    v1::Event e;
    ASSERT_TRUE(e.ParseFromString(r.message));
    if (!e.has_config_changed()) continue;
    seen = true;
    EXPECT_EQ(resp.set_config().generation(), e.config_changed().generation());
    ASSERT_EQ(1, e.config_changed().paths_size());
    EXPECT_EQ("usm.rho_l_per_px", e.config_changed().paths(0));
    EXPECT_NE(std::string::npos, e.config_changed().changed_by().find("127.0.0.1"));
  }
  EXPECT_TRUE(seen);
}

TEST(Service, EventsAreNumberedInOrderAcrossKinds) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto c = ready_client(*t);
  std::vector<RawClient::Record> seen;
  v1::Response resp;
  ASSERT_TRUE(c->request(subscribe_request(protocol::StreamKind::kEnhanced, protocol::Codec::kRaw, 1), &resp, &seen).is_ok());
  const std::uint32_t id = resp.subscribe().subscription_id();
  ASSERT_TRUE(c->request(set_request({"usm.rho_l_per_px=4"}), &resp, &seen).is_ok());
  v1::Request u;
  u.mutable_unsubscribe()->set_subscription_id(id);
  ASSERT_TRUE(c->request(u, &resp, &seen).is_ok());
  v1::Request g;
  g.mutable_get_info();
  ASSERT_TRUE(c->request(g, &resp, &seen).is_ok());  // by now every event above was queued before this reply
  std::vector<std::uint64_t> seqs;
  int kinds = 0;
  for (const auto& r : seen) {
    v1::Event e;
    if (r.header.type != MessageType::kEvent || !e.ParseFromString(r.message)) continue;
    seqs.push_back(e.event_sequence());
    kinds |= e.has_stream_state() ? 1 : (e.has_config_changed() ? 2 : 0);
  }
  EXPECT_EQ(3, kinds) << "stream-state and config events";
  ASSERT_GE(seqs.size(), 3u);  // started, config changed, stopped
  for (std::size_t i = 0; i < seqs.size(); ++i) {
    EXPECT_GT(seqs[i], 0u);
    if (i > 0) {
      EXPECT_GT(seqs[i], seqs[i - 1]);
    }
  }
}

TEST(Service, SubscribeRefusalsNameTheField) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto c = ready_client(*t);
  v1::Response resp;
  ASSERT_TRUE(c->request(subscribe_request(protocol::StreamKind::kDisparity, protocol::Codec::kJpeg), &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_INVALID_ARGUMENT, resp.result().code());
  EXPECT_EQ("subscribe.codec", resp.result().field());
  v1::Request r = subscribe_request(protocol::StreamKind::kEnhanced, protocol::Codec::kRaw);
  r.mutable_subscribe()->set_queue_depth(99);
  ASSERT_TRUE(c->request(r, &resp).is_ok());
  EXPECT_EQ("subscribe.queue_depth", resp.result().field());
  r = subscribe_request(protocol::StreamKind::kEnhanced, protocol::Codec::kRaw);
  r.mutable_subscribe()->set_stream(static_cast<v1::StreamKind>(42));
  ASSERT_TRUE(c->request(r, &resp).is_ok());
  EXPECT_EQ("subscribe.stream", resp.result().field());
  v1::Request u;
  u.mutable_unsubscribe()->set_subscription_id(77);
  ASSERT_TRUE(c->request(u, &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_NOT_FOUND, resp.result().code());
  // A request whose command this device does not know (empty oneof): an error, the connection stays.
  v1::Request none;
  ASSERT_TRUE(c->request(none, &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_INVALID_ARGUMENT, resp.result().code());
  v1::Request g;
  g.mutable_get_info();
  ASSERT_TRUE(c->request(g, &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_OK, resp.result().code());
}

TEST(Service, SnapshotDeliversOneFrameThenEnds) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto c = ready_client(*t);
  v1::Request r;
  r.mutable_snapshot()->set_stream(v1::STREAM_KIND_DISPARITY);
  r.mutable_snapshot()->set_codec(v1::CODEC_RAW);
  v1::Response resp;
  ASSERT_TRUE(c->request(r, &resp).is_ok());
  ASSERT_EQ(v1::RESULT_CODE_OK, resp.result().code()) << resp.result().message();
  const std::uint32_t id = resp.snapshot().subscription_id();
  v1::FrameHeader h;
  std::vector<std::uint8_t> px;
  ASSERT_TRUE(read_frame(*c, &h, &px).is_ok());
  EXPECT_EQ(id, h.subscription_id());
  EXPECT_EQ(v1::PIXEL_FORMAT_DISPARITY_F32, h.pixel_format());
  EXPECT_EQ(160u * 120u * 4u, px.size());
  float d0;
  std::memcpy(&d0, px.data(), 4);
  EXPECT_GT(d0, 0.0f);  // the test pattern's background is at 6 px
  EXPECT_EQ(v1::DISPARITY_SOURCE_GROUND_TRUTH, h.disparity_source());
  bool ended = false;
  for (int i = 0; i < 200 && !ended; ++i) {
    RawClient::Record rec;
    bool closed = false;
    ASSERT_TRUE(c->read(&rec, milliseconds(5000), &closed).is_ok());
    ASSERT_NE(MessageType::kFrame, rec.header.type) << "a second frame after a snapshot";
    v1::Event e;
    if (rec.header.type == MessageType::kEvent && e.ParseFromString(rec.message) && e.has_stream_state() &&
        e.stream_state().subscription_id() == id)
      ended = e.stream_state().state() == v1::STREAM_STATE_KIND_ENDED;
  }
  EXPECT_TRUE(ended);
}

// --- bad bytes close only that connection --------------------------------------

struct BadBytes {
  const char* name;
  std::function<std::vector<std::uint8_t>()> bytes;
  bool then_close;            // the client closes right after (a truncated message)
  protocol::ResultCode expect;   // the goodbye's code (when the client stays)
  const char* says;
};

class ServiceBadBytes : public ::testing::TestWithParam<int> {};

std::vector<BadBytes> bad_bytes_cases() {
  return {
      {"malformed bytes", [] { return std::vector<std::uint8_t>(64, 0xA5); }, false, protocol::ResultCode::kBadFormat, "magic"},
      {"oversized length prefix",
       [] {
         protocol::RecordHeader h;
         h.type = MessageType::kRequest;
         h.message_bytes = 0x7fffffff;
         std::vector<std::uint8_t> b(protocol::kRecordHeaderBytes);
         protocol::encode_record_header(h, b.data());
         return b;
       },
       false, protocol::ResultCode::kBadFormat, "exceeds the limit"},
      {"unknown message type",
       [] {
         auto b = protocol::encode_record(MessageType::kRequest, "x");
         b[5] = 200;
         return b;
       },
       false, protocol::ResultCode::kBadFormat, "unknown message type 200"},
      {"a request that does not parse",
       [] { return protocol::encode_record(MessageType::kRequest, std::string("\xff\xff\xff\xff\x0f", 5)); }, false,
       protocol::ResultCode::kBadFormat, "does not parse"},
      {"a record a client must not send",
       [] { return protocol::encode_record(MessageType::kFrame, "hdr"); }, false,
       protocol::ResultCode::kFailedPrecondition, "does not send FRAME"},
      {"a truncated message, then silence",
       [] {
         auto b = protocol::encode_record(MessageType::kRequest, std::string(100, 'x'));
         b.resize(protocol::kRecordHeaderBytes + 40);
         return b;
       },
       false, protocol::ResultCode::kTimeout, "truncated"},
      {"a truncated message, then close",
       [] {
         auto b = protocol::encode_record(MessageType::kRequest, std::string(100, 'x'));
         b.resize(protocol::kRecordHeaderBytes + 40);
         return b;
       },
       true, protocol::ResultCode::kOk, ""},
  };
}

TEST_P(ServiceBadBytes, ClosesOnlyThatConnectionWithAnError) {
  const BadBytes k = bad_bytes_cases()[static_cast<std::size_t>(GetParam())];
  SCOPED_TRACE(k.name);
  ServiceConfig cfg;
  // Only the "truncated, then silence" case waits for the idle timeout; the others
  // keep the default, so that a starved bystander is never closed for silence.
  if (k.expect == protocol::ResultCode::kTimeout) cfg.idle_timeout_ms = 1000;
  auto t = TestService::start(std::move(cfg));
  ASSERT_TRUE(t);
  auto bystander = ready_client(*t);
  v1::Response resp;
  ASSERT_TRUE(bystander->request(subscribe_request(protocol::StreamKind::kEnhanced, protocol::Codec::kRaw, 8), &resp).is_ok());
  auto bad = ready_client(*t, nullptr, 0, /*quiet=*/true);
  ASSERT_TRUE(bad->send_bytes(k.bytes()).is_ok());
  if (k.then_close) {
    bad.reset();
  } else {
    protocol::Result reason;
    bool ended = false;
    ASSERT_TRUE(bad->wait_goodbye(&reason, &ended).is_ok());
    EXPECT_EQ(k.expect, reason.code) << reason.message;
    EXPECT_NE(std::string::npos, reason.message.find(k.says)) << reason.message;
    EXPECT_TRUE(ended) << "the device kept the connection open";
  }
  // The other connection and the device carry on.
  v1::FrameHeader h;
  std::vector<std::uint8_t> px;
  { Status fs = read_frame(*bystander, &h, &px); ASSERT_TRUE(fs.is_ok()) << fs.to_string(); }
  v1::Request g;
  g.mutable_get_info();
  ASSERT_TRUE(bystander->request(g, &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_OK, resp.result().code());
  EXPECT_TRUE(ready_client(*t));  // a new client is served (and leaves again)
  EXPECT_TRUE(eventually([&] { return t->svc->statistics().connections.size() == 1; }))  // the bystander
      << t->svc->statistics().connections.size() << " connections";
}

INSTANTIATE_TEST_SUITE_P(Cases, ServiceBadBytes, ::testing::Range(0, 7));

TEST(Service, ASilentClientIsClosedAfterTheIdleTimeoutAndGetsHeartbeats) {
  ServiceConfig cfg;
  cfg.idle_timeout_ms = 800;
  cfg.heartbeat_ms = 100;
  auto t = TestService::start(std::move(cfg));
  ASSERT_TRUE(t);
  auto c = ready_client(*t, nullptr, 0, /*quiet=*/true);
  int heartbeats = 0;
  protocol::Result reason;
  bool goodbye = false;
  for (int i = 0; i < 1000; ++i) {
    RawClient::Record r;
    bool closed = false;
    Status s = c->read(&r, milliseconds(5000), &closed);
    if (closed || !s.is_ok()) break;
    if (r.header.type == MessageType::kHeartbeat) ++heartbeats;
    if (r.header.type == MessageType::kGoodbye) {
      v1::Goodbye g;
      g.ParseFromString(r.message);
      reason = protocol::from_proto(g.reason());
      goodbye = true;
    }
  }
  EXPECT_GE(heartbeats, 1);
  ASSERT_TRUE(goodbye);
  EXPECT_EQ(protocol::ResultCode::kTimeout, reason.code);
  EXPECT_NE(std::string::npos, reason.message.find("idle timeout")) << reason.message;
}

// A clock that moves only when the test moves it, and counts how often it was read.
class ManualClock {
 public:
  std::chrono::steady_clock::time_point now() {
    reads_.fetch_add(1);
    return base_ + std::chrono::nanoseconds(elapsed_ns_.load());
  }
  void advance(milliseconds d) { elapsed_ns_.fetch_add(std::chrono::nanoseconds(d).count()); }
  int reads() const { return reads_.load(); }

 private:
  const std::chrono::steady_clock::time_point base_ = std::chrono::steady_clock::now();
  std::atomic<std::int64_t> elapsed_ns_{0};
  std::atomic<int> reads_{0};
};

TEST(Service, HeartbeatsKeepAQuietClientConnected) {
  // The idle timeout is counted on the test's clock (ServerOptions::idle_clock):
  // however late this thread or the device's runs, the device sees the idle times
  // below and no others.
  auto clock = std::make_shared<ManualClock>();
  ServiceConfig cfg;
  cfg.idle_timeout_ms = 4000;  // on the test's clock; in real time it only bounds the handshake
  cfg.adjust = [clock](device::ServiceOptions& o) { o.server.idle_clock = [clock] { return clock->now(); }; };
  auto t = TestService::start(std::move(cfg));
  ASSERT_TRUE(t);
  auto c = ready_client(*t, nullptr, 0, /*quiet=*/true);
  ASSERT_TRUE(c);
  v1::Heartbeat hb;
  // Three idle timeouts' worth of heartbeats only, one each quarter of it. The
  // clock moves on once the device has read it after the heartbeat went out
  // (its wait after the heartbeat, or the check just before it takes it): so no
  // wait of the device ever spans more than two quarters.
  for (int i = 0; i < 12; ++i) {
    clock->advance(milliseconds(1000));
    const int reads = clock->reads();
    ASSERT_TRUE(c->send(MessageType::kHeartbeat, hb.SerializeAsString()).is_ok());
    ASSERT_TRUE(eventually([&] { return clock->reads() > reads; })) << "the device did not read its clock again";
  }
  v1::Request g;
  g.mutable_get_info();
  v1::Response resp;
  ASSERT_TRUE(c->request(g, &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_OK, resp.result().code());
  // Without heartbeats, the same client is closed for silence once the clock
  // passes the idle timeout: it was the heartbeats that kept it. The device starts
  // counting that silence when it goes back to waiting after the response, which on
  // a loaded machine can come after the test's advance: then it waits for a clock
  // that no longer moves. So the clock moves on by a whole idle timeout again after
  // every 8 s of real time without the GOODBYE (the device looks at its clock at
  // least every 4 s, its idle timeout in real time), at most 5 times.
  protocol::Result reason;
  bool goodbye = false, ended = false;
  std::string end;  // how the stream ended without a GOODBYE: closed, or the read's error
  for (int round = 0; round < 5 && !goodbye && !ended; ++round) {
    clock->advance(milliseconds(4001));
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(8);
    while (!goodbye && !ended && std::chrono::steady_clock::now() < until) {
      RawClient::Record r;
      bool closed = false;
      const Status s = c->read(&r, milliseconds(10000), &closed);  // the device's heartbeats come every 300 ms
      if (closed || !s.is_ok()) {
        ended = true;
        end = closed ? "closed" : s.to_string();
      } else if (r.header.type == MessageType::kGoodbye) {
        v1::Goodbye g;
        ASSERT_TRUE(g.ParseFromString(r.message));
        reason = protocol::from_proto(g.reason());
        goodbye = true;
      }
    }
  }
  ASSERT_TRUE(goodbye) << (ended ? "the connection ended without a GOODBYE (" + end + ")"
                                 : std::string("no GOODBYE after 5 idle timeouts"));
  EXPECT_EQ(protocol::ResultCode::kTimeout, reason.code) << reason.message;
  EXPECT_NE(std::string::npos, reason.message.find("idle timeout")) << reason.message;
}

// --- slow and vanishing clients ------------------------------------------------

long rss_kib() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

TEST(Service, AClientThatNeverReadsLosesFramesWhileAnotherGetsEveryOne) {
  ServiceConfig cfg;
  cfg.width = 256;
  cfg.height = 192;
  cfg.fps = 30;
  // The sleeper must still be connected when the statistics are read: on a busy
  // machine the 30 frames below take longer than the default send-stall / idle
  // timeout, which would close it and take its counters with it (under tsan on a
  // loaded machine they took over 60 s).
  cfg.idle_timeout_ms = 600000;
  auto t = TestService::start(std::move(cfg));
  ASSERT_TRUE(t);
  const std::uint64_t frame_bytes = 256 * 192 * 3;
  // The sleeper: two raw streams, a tiny receive buffer, and it never reads.
  auto sleeper = ready_client(*t, nullptr, 4096);
  v1::Response resp;
  ASSERT_TRUE(sleeper->request(subscribe_request(protocol::StreamKind::kEnhanced, protocol::Codec::kRaw, 1), &resp).is_ok());
  ASSERT_TRUE(sleeper->request(subscribe_request(protocol::StreamKind::kRawLeft, protocol::Codec::kRaw, 1), &resp).is_ok());
  // The reader takes every frame as it comes.
  auto reader = ready_client(*t);
  ASSERT_TRUE(reader->request(subscribe_request(protocol::StreamKind::kEnhanced, protocol::Codec::kRaw, 16), &resp).is_ok());
  v1::FrameHeader h;
  std::vector<std::uint8_t> px;
  ASSERT_TRUE(read_frame(*reader, &h, &px).is_ok());
  // The processor (and its buffers) is made off the frame path while the first,
  // plain frames flow: measure from the first enhanced frame on.
  for (int i = 0; i < 300 && h.plain(); ++i) ASSERT_TRUE(read_frame(*reader, &h, &px).is_ok());
  ASSERT_FALSE(h.plain()) << "no enhanced frame";
  const long rss0 = rss_kib();
  std::uint64_t expect = h.output_sequence() + 1;
  const int n = 30;
  for (int i = 0; i < n; ++i) {
    ASSERT_TRUE(read_frame(*reader, &h, &px).is_ok());
    EXPECT_EQ(expect, h.output_sequence()) << "the reader missed a frame";
    EXPECT_EQ(0u, h.subscription_dropped_frames());
    expect = h.output_sequence() + 1;
  }
  const long rss1 = rss_kib();
  const auto st = t->svc->statistics();
  std::uint64_t sleeper_drops = 0, reader_drops = 0;
  std::uint32_t sleeper_queued = 0;
  for (const auto& c : st.connections)
    for (const auto& s : c.subscriptions) {
      if (s.queue_depth == 1) {
        sleeper_drops += s.frames_dropped;
        sleeper_queued = std::max(sleeper_queued, s.queued_frames);
      } else {
        reader_drops += s.frames_dropped;
      }
    }
  EXPECT_GT(sleeper_drops, 15u) << "the sleeper should have lost most of its frames";
  EXPECT_EQ(0u, reader_drops);
  EXPECT_LE(sleeper_queued, 1u);
  // Bounded: what the queues ever held is at most each queue's depth in frames,
  // plus a frame the sleeper's connection may still hold for sending.
  EXPECT_LE(st.frame_queue_bytes_max, (1 + 1 + 16 + 2) * frame_bytes);
  // And the process did not grow with the frames the sleeper did not read: it was
  // offered about 2 * n frames (8.8 MB); its queues hold 2 at most.
  std::printf("[ memory ] %d frames: RSS %ld -> %ld KiB, queue high-water %llu bytes, sleeper lost %llu\n", n, rss0,
              rss1, static_cast<unsigned long long>(st.frame_queue_bytes_max),
              static_cast<unsigned long long>(sleeper_drops));
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  // Not under the sanitizers, which the queue bound above still holds to: ASan's
  // quarantine keeps freed memory mapped on purpose, and TSan's allocator recycles
  // chunks per thread and maps shadow for every heap page it hands out for the first
  // time: the process grows by a few MiB with the queues at their bound.
  EXPECT_LT(rss1 - rss0, 4 * 1024) << "RSS grew by " << (rss1 - rss0) << " KiB";
#endif
}

TEST(Service, AClientDisconnectingMidFrameHarmsNoOne) {
  ServiceConfig cfg;
  cfg.width = 480;
  cfg.height = 360;  // 518 KB raw: several FRAME_DATA records per frame
  auto t = TestService::start(std::move(cfg));
  ASSERT_TRUE(t);
  auto other = ready_client(*t);
  v1::Response resp;
  ASSERT_TRUE(other->request(subscribe_request(protocol::StreamKind::kEnhanced, protocol::Codec::kJpeg, 8), &resp).is_ok());
  for (int round = 0; round < 3; ++round) {
    auto c = ready_client(*t);
    ASSERT_TRUE(c->request(subscribe_request(protocol::StreamKind::kRawLeft, protocol::Codec::kRaw, 2), &resp).is_ok());
    RawClient::Record r;
    bool closed = false;
    do {
      ASSERT_TRUE(c->read(&r, milliseconds(10000), &closed).is_ok());
      ASSERT_FALSE(closed);
    } while (r.header.type != MessageType::kFrame);
    v1::FrameHeader h;
    h.ParseFromString(r.message);
    ASSERT_GT(h.payload_bytes(), r.payload.size()) << "the frame fitted one record";
    // Vanish mid-frame, abruptly (RST).
    linger l{1, 0};
    ::setsockopt(c->stream().fd(), SOL_SOCKET, SO_LINGER, &l, sizeof l);
    c.reset();
  }
  v1::FrameHeader h;
  std::vector<std::uint8_t> px;
  ASSERT_TRUE(read_frame(*other, &h, &px).is_ok());
  EXPECT_TRUE(ready_client(*t));  // a new client is served (and leaves again)
  EXPECT_TRUE(eventually([&] { return t->svc->statistics().connections.size() == 1; }))  // `other` only
      << t->svc->statistics().connections.size() << " connections";
}

TEST(Service, ControlRepliesOvertakeFrameData) {
  ServiceConfig cfg;
  // 11 MB raw (88 FRAME_DATA records): more than loopback TCP can buffer (the send
  // buffer autotunes to at most 4 MiB, the client's receive buffer is 64 KiB), so
  // most of the frame is still to be written when the request arrives, however
  // loaded the machine (at 2.7 MB the whole frame could sit in the buffers first).
  cfg.width = 2560;
  cfg.height = 1440;
  cfg.levels = 1;
  cfg.fps = 5;
  // No depth-cue processor: the raw stream does not need one, and enhancing pictures
  // this large is what made the test take minutes in a sanitizer build (a frame took
  // seconds to leave the frame loop); the framing of the raw frames is the same.
  cfg.wait_enhanced = false;
  cfg.adjust = [](device::ServiceOptions& o) {
    o.wrap_processors = [](device::ProcessorFactory f) {
      f.make = nullptr;
      return f;
    };
  };
  auto t = TestService::start(std::move(cfg));
  ASSERT_TRUE(t);
  auto c = ready_client(*t, nullptr, 65536);
  v1::Response resp;
  ASSERT_TRUE(c->request(subscribe_request(protocol::StreamKind::kRawLeft, protocol::Codec::kRaw, 1), &resp).is_ok());
  RawClient::Record r;
  bool closed = false;
  do {
    ASSERT_TRUE(c->read(&r, milliseconds(20000), &closed).is_ok());
    ASSERT_FALSE(closed);
  } while (r.header.type != MessageType::kFrame);
  v1::FrameHeader h;
  h.ParseFromString(r.message);
  std::uint64_t got = r.payload.size();
  // Ask while the frame is being sent.
  v1::Request g;
  g.set_request_id(4242);
  g.mutable_get_statistics();
  ASSERT_TRUE(c->send(MessageType::kRequest, g.SerializeAsString()).is_ok());
  bool answered_mid_frame = false;
  while (got < h.payload_bytes()) {
    ASSERT_TRUE(c->read(&r, milliseconds(20000), &closed).is_ok());
    ASSERT_FALSE(closed);
    if (r.header.type == MessageType::kFrameData) got += r.payload.size();
    if (r.header.type == MessageType::kResponse) {
      answered_mid_frame = got < h.payload_bytes();
      break;
    }
  }
  EXPECT_TRUE(answered_mid_frame) << "the response waited for the whole frame (" << got << " of "
                                  << h.payload_bytes() << " bytes first)";
}

TEST(Service, TooManySubscriptionsAreRefused) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto c = ready_client(*t);
  v1::Response resp;
  for (int i = 0; i < 8; ++i) {
    ASSERT_TRUE(c->request(subscribe_request(protocol::StreamKind::kEnhanced, protocol::Codec::kRaw, 1), &resp).is_ok());
    ASSERT_EQ(v1::RESULT_CODE_OK, resp.result().code());
  }
  ASSERT_TRUE(c->request(subscribe_request(protocol::StreamKind::kEnhanced, protocol::Codec::kRaw, 1), &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_UNAVAILABLE, resp.result().code());
  EXPECT_NE(std::string::npos, resp.result().message().find("too many subscriptions"));
}

// --- camera lost and back ---------------------------------------------------------

/// Wraps the test pattern; `gone` makes it fail like an unplugged camera.
class FlakySource final : public capture::FrameSource {
 public:
  explicit FlakySource(std::shared_ptr<std::atomic<bool>> gone) : inner_(cfg()), gone_(std::move(gone)) {}
  static capture::TestPatternConfig cfg() {
    capture::TestPatternConfig c;
    c.width = 160;
    c.height = 120;
    c.fps = 20;
    c.still = true;
    return c;
  }
  capture::SourceInfo info() const override { return inner_.info(); }
  Status start() override {
    if (gone_->load()) return {StatusCode::kUnavailable, "camera unplugged"};
    return inner_.start();
  }
  Status next(capture::CapturedFrame& f, std::chrono::milliseconds timeout) override {
    if (gone_->load()) return {StatusCode::kUnavailable, "camera unplugged"};
    return inner_.next(f, timeout);
  }
  void interrupt() override { inner_.interrupt(); }
  void stop() override { inner_.stop(); }

 private:
  capture::TestPatternSource inner_;
  std::shared_ptr<std::atomic<bool>> gone_;
};

TEST(Service, CameraLostAndBackAreEventsAndTheStreamResumes) {
  auto gone = std::make_shared<std::atomic<bool>>(false);
  ServiceConfig cfg;
  cfg.source = std::make_unique<FlakySource>(gone);
  auto t = TestService::start(std::move(cfg));
  ASSERT_TRUE(t);
  auto c = ready_client(*t);
  v1::Response resp;
  ASSERT_TRUE(c->request(subscribe_request(protocol::StreamKind::kEnhanced, protocol::Codec::kRaw, 2), &resp).is_ok());
  v1::FrameHeader h;
  std::vector<std::uint8_t> px;
  ASSERT_TRUE(read_frame(*c, &h, &px).is_ok());
  // Past the cold-start plain pictures: the last good frame repeated below is enhanced.
  for (int i = 0; i < 300 && h.plain(); ++i) ASSERT_TRUE(read_frame(*c, &h, &px).is_ok());
  ASSERT_FALSE(h.plain()) << "no enhanced frame";
  EXPECT_FALSE(h.stale());
  const std::vector<std::uint8_t> live_px = px;
  gone->store(true);
  // CAMERA_LOST, STALLED, then the last good frame once more, marked stale; every
  // frame before the stall is live.
  bool lost = false, stalled = false, stale = false;
  std::uint64_t last_live = h.output_sequence();
  for (int i = 0; i < 500 && !(lost && stalled && stale); ++i) {
    RawClient::Record r;
    bool closed = false;
    ASSERT_TRUE(c->read(&r, milliseconds(5000), &closed).is_ok());
    if (r.header.type == MessageType::kFrame) {
      v1::FrameHeader fh;
      ASSERT_TRUE(fh.ParseFromString(r.message));
      if (!fh.stale()) {
        EXPECT_FALSE(stalled) << "a live frame after the stall";
        last_live = fh.output_sequence();
        continue;
      }
      EXPECT_TRUE(stalled) << "the stale frame comes after STALLED";
      EXPECT_FALSE(stale) << "one stale frame per stall";
      EXPECT_GE(fh.output_sequence(), last_live) << "the stale frame repeats the last good one";
      stale = true;
      continue;
    }
    v1::Event e;
    if (r.header.type != MessageType::kEvent || !e.ParseFromString(r.message)) continue;
    if (e.has_camera_lost()) {
      lost = true;
      EXPECT_NE(std::string::npos, e.camera_lost().reason().find("unplugged")) << e.camera_lost().reason();
    }
    if (e.has_stream_state() && e.stream_state().state() == v1::STREAM_STATE_KIND_STALLED) stalled = true;
  }
  ASSERT_TRUE(lost);
  EXPECT_TRUE(stalled);
  EXPECT_TRUE(stale);
  EXPECT_FALSE(t->svc->statistics().camera_connected);

  // A snapshot while the camera is lost is answered at once, with the last good
  // frame marked stale (the test pattern is still: the same picture).
  {
    auto c2 = ready_client(*t);
    v1::Request r;
    r.mutable_snapshot()->set_stream(v1::STREAM_KIND_ENHANCED);
    r.mutable_snapshot()->set_codec(v1::CODEC_RAW);
    v1::Response sresp;
    ASSERT_TRUE(c2->request(r, &sresp).is_ok());
    ASSERT_EQ(v1::RESULT_CODE_OK, sresp.result().code()) << sresp.result().message();
    v1::FrameHeader sh;
    std::vector<std::uint8_t> spx;
    ASSERT_TRUE(read_frame(*c2, &sh, &spx, milliseconds(5000)).is_ok()) << "a snapshot while lost must not hang";
    EXPECT_TRUE(sh.stale());
    EXPECT_EQ(sresp.snapshot().subscription_id(), sh.subscription_id());
    EXPECT_EQ(live_px, spx);
  }
  gone->store(false);
  bool back = false;
  for (int i = 0; i < 500 && !back; ++i) {
    RawClient::Record r;
    bool closed = false;
    ASSERT_TRUE(c->read(&r, milliseconds(5000), &closed).is_ok());
    v1::Event e;
    if (r.header.type == MessageType::kEvent && e.ParseFromString(r.message) && e.has_camera_back()) back = true;
  }
  ASSERT_TRUE(back);
  ASSERT_TRUE(read_frame(*c, &h, &px).is_ok());  // frames flow again, live
  EXPECT_FALSE(h.stale());
  EXPECT_TRUE(t->svc->statistics().camera_connected);
}

TEST(Service, DiscoveryFindsTheService) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  std::vector<protocol::DiscoveredDevice> found;
  ASSERT_TRUE(protocol::discover({"127.0.0.1:" + std::to_string(t->svc->discovery_port())}, 0, milliseconds(500), &found)
                  .is_ok());
  ASSERT_EQ(1u, found.size());
  EXPECT_EQ(t->uri, found[0].control_uri);
  EXPECT_EQ("depthcue-sim", found[0].identity.model);
}

TEST(Service, StatisticsCountFramesAndStages) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  // Three enhanced frames (the cold-start plain ones carry no depth-cue stages).
  ASSERT_TRUE(eventually([&] {
    const auto s = t->svc->statistics();
    return s.frames_processed >= s.frames_plain + 3;
  }));
  const auto st = t->svc->statistics();
  EXPECT_GE(st.frames_captured, st.frames_processed);
  EXPECT_EQ("cpu", st.backend);
  EXPECT_EQ(protocol::DisparitySource::kGroundTruth, st.disparity_source);
  EXPECT_TRUE(st.camera_connected);
  std::vector<std::string> names;
  for (const auto& s : st.stages) names.push_back(s.name);
  for (const char* want : {"capture", "queue", "stereo", "to_lab", "recompose", "encode"})
    EXPECT_NE(names.end(), std::find(names.begin(), names.end(), want)) << want;
  EXPECT_GT(st.device_latency_mean_ms, 0.0);
}

}  // namespace
}  // namespace depthcue::testing
