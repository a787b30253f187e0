// The device against broken and hostile peers (docs/SECURITY.md, "Hardening
// against broken and hostile peers"): each test reproduces one way a peer on
// loopback could break other clients or the device, with real sockets and a
// real in-process service, and checks that it no longer does.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>
#include <spdlog/sinks/base_sink.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <condition_variable>
#include <future>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "depthcue/device/peer_log.h"
#include "depthcue/protocol/utf8.h"
#include "service_fixture.h"

namespace depthcue::testing {
namespace {

// Sends `req` and returns the raw RESPONSE message (other records skipped), so a
// test sees whether it parses instead of the fixture hiding it.
Status raw_response(RawClient& c, const v1::Request& req, std::uint64_t id, std::string* message) {
  v1::Request r = req;
  r.set_request_id(id);
  Status s = c.send(protocol::MessageType::kRequest, r.SerializeAsString());
  if (!s.is_ok()) return s;
  for (int i = 0; i < 10000; ++i) {
    RawClient::Record rec;
    bool closed = false;
    s = c.read(&rec, milliseconds(10000), &closed);
    if (!s.is_ok()) return s;
    if (closed) return {StatusCode::kIoError, "closed before the response"};
    if (rec.header.type == protocol::MessageType::kResponse) {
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
  EXPECT_TRUE(protocol::is_valid_utf8(resp.get_info().config_origin()));
  EXPECT_NE(std::string::npos, resp.get_info().config_origin().find("unusable")) << resp.get_info().config_origin();
}

TEST(Hardening, AClientNameCutInsideACharacterLeavesStatisticsParseable) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto named = RawClient::connect(t->port);
  ASSERT_TRUE(named);
  v1::Hello h;
  h.set_protocol_major(protocol::kProtocolMajor);
  h.set_protocol_minor(protocol::kProtocolMinor);
  // 199 ASCII bytes and a 2-byte character: the device's 200-byte cut falls inside it.
  h.set_client_name(std::string(199, 'n') + "\xc3\xa9 and more");
  ASSERT_TRUE(named->send(protocol::MessageType::kHello, h.SerializeAsString()).is_ok());
  named->start_heartbeats(milliseconds(100));

  auto other = RawClient::connect(t->port);
  ASSERT_TRUE(other);
  v1::HelloReply hr;
  ASSERT_TRUE(other->hello(&hr).is_ok());
  // Both connected and the named one's HELLO taken (a slow build may answer the
  // other's handshake first).
  ASSERT_TRUE(eventually([&] {
    const auto conns = t->svc->statistics().connections;
    if (conns.size() != 2) return false;
    for (const auto& c : conns)
      if (c.client_name.rfind("nnn", 0) == 0) return true;
    return false;
  }));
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

// --- Connection slots ----------------------------------------------------------

v1::Hello hello_message() {
  v1::Hello h;
  h.set_protocol_major(protocol::kProtocolMajor);
  h.set_protocol_minor(protocol::kProtocolMinor);
  h.set_client_name("trickling client");
  return h;
}

// Sends `bytes` one at a time, `gap` apart, until done or the socket refuses.
std::thread trickle(RawClient& c, std::vector<std::uint8_t> bytes, milliseconds gap) {
  return std::thread([&c, bytes = std::move(bytes), gap] {
    for (std::uint8_t b : bytes) {
      if (!c.send_bytes({b}).is_ok()) return;
      std::this_thread::sleep_for(gap);
    }
  });
}

TEST(Hardening, AHelloTrickledInIsCutAtTheHandshakeTimeout) {
  ServiceConfig cfg;
  cfg.idle_timeout_ms = 5000;
  cfg.adjust = [](device::ServiceOptions& o) { o.server.handshake_timeout = milliseconds(600); };
  auto t = TestService::start(std::move(cfg));
  ASSERT_TRUE(t);
  auto c = RawClient::connect(t->port);
  ASSERT_TRUE(c);
  // Each byte well within the idle timeout, the record far slower than the handshake timeout.
  std::thread sender = trickle(*c, protocol::encode_record(protocol::MessageType::kHello, hello_message().SerializeAsString()),
                               milliseconds(100));
  protocol::Result reason;
  bool ended = false;
  Status s = c->wait_goodbye(&reason, &ended);
  c->stream().shutdown();
  sender.join();
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(protocol::ResultCode::kTimeout, reason.code);
  EXPECT_NE(std::string::npos, reason.message.find("handshake timeout")) << reason.message;
}

TEST(Hardening, ARequestTrickledInIsCutAtTheRecordTimeout) {
  ServiceConfig cfg;
  cfg.idle_timeout_ms = 5000;
  cfg.heartbeat_ms = 1000;
  cfg.adjust = [](device::ServiceOptions& o) { o.server.record_timeout = milliseconds(600); };
  auto t = TestService::start(std::move(cfg));
  ASSERT_TRUE(t);
  auto c = RawClient::connect(t->port);
  ASSERT_TRUE(c);
  v1::HelloReply hr;
  ASSERT_TRUE(c->hello(&hr).is_ok());
  v1::Request req = get_info_request();
  req.set_request_id(1);
  std::thread sender = trickle(*c, protocol::encode_record(protocol::MessageType::kRequest, req.SerializeAsString()),
                               milliseconds(100));
  protocol::Result reason;
  bool ended = false;
  Status s = c->wait_goodbye(&reason, &ended);
  c->stream().shutdown();
  sender.join();
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(protocol::ResultCode::kTimeout, reason.code);
  EXPECT_NE(std::string::npos, reason.message.find("truncated record")) << reason.message;
}

TEST(Hardening, OnePeerAddressCannotTakeEverySlot) {
  ServiceConfig cfg;
  cfg.adjust = [](device::ServiceOptions& o) {
    o.server.max_connections = 6;
    o.server.max_connections_per_peer = 3;
  };
  auto t = TestService::start(std::move(cfg));
  ASSERT_TRUE(t);
  std::vector<std::unique_ptr<RawClient>> mine;
  for (int i = 0; i < 3; ++i) {
    mine.push_back(RawClient::connect(t->port));
    ASSERT_TRUE(mine.back());
    v1::HelloReply hr;
    ASSERT_TRUE(mine.back()->hello(&hr).is_ok());
    ASSERT_EQ(v1::RESULT_CODE_OK, hr.result().code());
    mine.back()->start_heartbeats(milliseconds(100));
  }
  // A fourth from the same address is refused, naming the limit.
  auto extra = RawClient::connect(t->port);
  ASSERT_TRUE(extra);
  protocol::Result reason;
  bool ended = false;
  ASSERT_TRUE(extra->wait_goodbye(&reason, &ended).is_ok());
  EXPECT_EQ(protocol::ResultCode::kResourceExhausted, reason.code);
  EXPECT_NE(std::string::npos, reason.message.find("per peer address")) << reason.message;
  // Another address still gets in.
  auto other = RawClient::connect_from("127.0.0.2", t->port);
  ASSERT_TRUE(other);
  v1::HelloReply hr;
  ASSERT_TRUE(other->hello(&hr).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_OK, hr.result().code()) << hr.result().message();
}

TEST(Hardening, UnfinishedHandshakesHoldOnlyTheirOwnFewPlaces) {
  ServiceConfig cfg;
  cfg.adjust = [](device::ServiceOptions& o) {
    o.server.max_handshaking = 2;
    o.server.handshake_timeout = milliseconds(3000);
  };
  auto t = TestService::start(std::move(cfg));
  ASSERT_TRUE(t);
  // Two peers that connect and say nothing fill the handshake places...
  auto silent1 = RawClient::connect_from("127.0.0.3", t->port);
  auto silent2 = RawClient::connect_from("127.0.0.4", t->port);
  ASSERT_TRUE(silent1 && silent2);
  ASSERT_TRUE(eventually([&] { return t->svc->statistics().connections.size() == 2; }));
  auto third = RawClient::connect_from("127.0.0.5", t->port);
  ASSERT_TRUE(third);
  protocol::Result reason;
  bool ended = false;
  ASSERT_TRUE(third->wait_goodbye(&reason, &ended).is_ok());
  EXPECT_EQ(protocol::ResultCode::kResourceExhausted, reason.code);
  EXPECT_NE(std::string::npos, reason.message.find("handshake")) << reason.message;
  // ...and once one of them leaves, a client that says HELLO gets an established slot.
  silent1->stream().shutdown();
  silent1.reset();
  bool in = false;
  for (int i = 0; i < 100 && !in; ++i) {
    auto good = RawClient::connect(t->port);
    ASSERT_TRUE(good);
    v1::HelloReply hr;
    in = good->hello(&hr).is_ok() && hr.result().code() == v1::RESULT_CODE_OK;
    if (!in) std::this_thread::sleep_for(milliseconds(50));
  }
  EXPECT_TRUE(in);
}

// --- The control queue ----------------------------------------------------------

TEST(Hardening, ARefusalDoesNotEchoALongPathBack) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto c = RawClient::connect(t->port);
  ASSERT_TRUE(c);
  v1::HelloReply hr;
  ASSERT_TRUE(c->hello(&hr).is_ok());
  // Echoed twice (field and message) it made a reply over the 1 MiB record limit.
  v1::Request req;
  req.mutable_set_config()->mutable_update_mask()->add_paths(std::string(600 * 1024, 'p'));
  std::string msg;
  ASSERT_TRUE(raw_response(*c, req, 1, &msg).is_ok());
  v1::Response resp;
  ASSERT_TRUE(resp.ParseFromString(msg));
  EXPECT_EQ(v1::RESULT_CODE_INVALID_ARGUMENT, resp.result().code());
  EXPECT_LE(resp.result().message().size(), 4096u);
  EXPECT_LE(resp.result().field().size(), 256u);
  EXPECT_NE(std::string::npos, resp.result().message().find("614400 bytes")) << resp.result().message();
  EXPECT_LT(msg.size(), 8192u);
}

// Fewer requests than the 1024 records the control queue takes, more bytes than an
// 8 KiB queue, the socket's unsent 128 KiB and a small receive buffer together:
// refusals of a 128-byte path (quoted whole, twice: some 400 bytes a response),
// request ids 1 to 1000, as one run of bytes.
std::vector<std::uint8_t> refused_requests() {
  v1::Request refused;
  refused.mutable_set_config()->mutable_update_mask()->add_paths(std::string(128, 'q'));
  std::vector<std::uint8_t> batch;
  for (std::size_t i = 0; i < 1000; ++i) {
    v1::Request req = refused;
    req.set_request_id(i + 1);
    const auto rec = protocol::encode_record(protocol::MessageType::kRequest, req.SerializeAsString());
    batch.insert(batch.end(), rec.begin(), rec.end());
  }
  return batch;
}

// A service whose control queue takes 8 KiB, and a client with a 4 KiB receive
// buffer that has sent refused_requests() and read nothing yet.
void start_a_client_that_does_not_read(std::unique_ptr<TestService>* t, std::unique_ptr<RawClient>* c) {
  ServiceConfig cfg;
  cfg.adjust = [](device::ServiceOptions& o) { o.server.control_queue_bytes = 8 * 1024; };
  *t = TestService::start(std::move(cfg));
  ASSERT_TRUE(*t);
  *c = RawClient::connect((*t)->port, 4096);
  ASSERT_TRUE(*c);
  v1::HelloReply hr;
  ASSERT_TRUE((*c)->hello(&hr).is_ok());
  ASSERT_TRUE((*c)->send_bytes(refused_requests()).is_ok());
}

TEST(Hardening, AClientThatDoesNotReadIsCutByTheBytesItLetsWait) {
  std::unique_ptr<TestService> t;
  std::unique_ptr<RawClient> c;
  ASSERT_NO_FATAL_FAILURE(start_a_client_that_does_not_read(&t, &c));
  // Only now read: what was queued, then the GOODBYE.
  std::this_thread::sleep_for(milliseconds(500));
  protocol::Result reason;
  bool ended = false;
  ASSERT_TRUE(c->wait_goodbye(&reason, &ended).is_ok());
  EXPECT_EQ(protocol::ResultCode::kResourceExhausted, reason.code);
  EXPECT_NE(std::string::npos, reason.message.find("bytes of control records")) << reason.message;
}

// Lines the default logger writes, until one holds `text` (thread-safe: a test
// waits for a line that the service's threads log). Peer lines are not rate-limited
// meanwhile; the previous logger and rate come back at the end.
class LogLineWaiter : public spdlog::sinks::base_sink<std::mutex> {
 public:
  explicit LogLineWaiter(std::string text) : text_(std::move(text)) {}
  bool wait(milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    return seen_cv_.wait_for(lock, timeout, [&] { return seen_; });
  }

 protected:
  void sink_it_(const spdlog::details::log_msg& m) override {
    if (std::string_view(m.payload.data(), m.payload.size()).find(text_) != std::string_view::npos) {
      seen_ = true;
      seen_cv_.notify_all();
    }
  }
  void flush_() override {}

 private:
  const std::string text_;
  bool seen_ = false;
  std::condition_variable seen_cv_;
};

class WaitForLogLine {
 public:
  explicit WaitForLogLine(std::string text)
      : sink_(std::make_shared<LogLineWaiter>(std::move(text))),
        previous_(spdlog::default_logger()),
        previous_rate_(device::peer_log_limiter().rate()) {
    auto logger = std::make_shared<spdlog::logger>("waited", sink_);
    logger->set_level(spdlog::level::info);
    spdlog::set_default_logger(logger);
    device::peer_log_limiter().set_rate(1e9, 1e9);
  }
  ~WaitForLogLine() {
    spdlog::set_default_logger(previous_);
    device::peer_log_limiter().set_rate(previous_rate_.per_s, previous_rate_.burst);
  }
  bool wait(milliseconds timeout) { return sink_->wait(timeout); }

 private:
  std::shared_ptr<LogLineWaiter> sink_;
  std::shared_ptr<spdlog::logger> previous_;
  device::LogRateLimiter::Rate previous_rate_;
};

// The same cut, with the client reading nothing until the device has cut it: the
// device decides while its socket is full, when its writer may be waiting for the
// socket to take a response. A writer whose wait the closing ended used to take that
// for the end of the connection and close without the rest and the GOODBYE (none
// lost here, in order, with the GOODBYE last).
TEST(Hardening, AClientCutWhileItsSocketIsFullStillGetsTheRestAndTheGoodbye) {
  WaitForLogLine cut("closing: the client does not read");
  std::unique_ptr<TestService> t;
  std::unique_ptr<RawClient> c;
  ASSERT_NO_FATAL_FAILURE(start_a_client_that_does_not_read(&t, &c));
  ASSERT_TRUE(cut.wait(milliseconds(120000))) << "the device never cut the client";
  std::uint64_t last_id = 0;
  bool in_order = true;
  bool goodbye = false;
  protocol::Result reason;
  std::string end;  // how the stream ended: an orderly close, or the read's error
  for (;;) {
    RawClient::Record rec;
    bool closed = false;
    const Status s = c->read(&rec, milliseconds(10000), &closed);
    if (closed || (!s.is_ok() && s.code() == StatusCode::kIoError)) {
      end = closed ? "closed in order" : s.message();
      break;
    }
    ASSERT_TRUE(s.is_ok()) << s.message();
    if (rec.header.type == protocol::MessageType::kResponse) {
      v1::Response r;
      ASSERT_TRUE(r.ParseFromString(rec.message));
      // None is lost or reordered: the one whose wait the cut ended comes next.
      in_order = in_order && r.request_id() == last_id + 1;
      last_id = r.request_id();
    }
    if (rec.header.type == protocol::MessageType::kGoodbye) {
      v1::Goodbye g;
      ASSERT_TRUE(g.ParseFromString(rec.message));
      reason = protocol::from_proto(g.reason());
      goodbye = true;
    }
  }
  ASSERT_TRUE(goodbye) << "closed without a GOODBYE after the response to request " << last_id << " (" << end
                       << ")";
  EXPECT_EQ(protocol::ResultCode::kResourceExhausted, reason.code);
  EXPECT_TRUE(in_order) << "a response was lost or reordered (the last: " << last_id << ")";
  EXPECT_GT(last_id, 0u);
}

// --- Distinct encodings -----------------------------------------------------------

v1::Request jpeg_subscription(int quality) {
  v1::Request r = subscribe_request(protocol::StreamKind::kEnhanced, protocol::Codec::kJpeg);
  r.mutable_subscribe()->set_jpeg_quality(static_cast<std::uint32_t>(quality));
  return r;
}

TEST(Hardening, DistinctJpegQualitiesAreCappedAndSharedQualitiesAreNot) {
  ServiceConfig cfg;
  cfg.adjust = [](device::ServiceOptions& o) { o.server.max_jpeg_outputs = 2; };
  auto t = TestService::start(std::move(cfg));
  ASSERT_TRUE(t);
  if (!t->svc->info().capabilities.has_codec(protocol::Codec::kJpeg)) GTEST_SKIP() << "a build without JPEG";
  auto a = RawClient::connect(t->port);
  auto b = RawClient::connect(t->port);
  ASSERT_TRUE(a && b);
  v1::HelloReply hr;
  ASSERT_TRUE(a->hello(&hr).is_ok());
  ASSERT_TRUE(b->hello(&hr).is_ok());
  v1::Response resp;
  ASSERT_TRUE(a->request(jpeg_subscription(80), &resp).is_ok());
  ASSERT_EQ(v1::RESULT_CODE_OK, resp.result().code()) << resp.result().message();
  ASSERT_TRUE(a->request(jpeg_subscription(81), &resp).is_ok());
  ASSERT_EQ(v1::RESULT_CODE_OK, resp.result().code()) << resp.result().message();
  const std::uint32_t q81 = resp.subscribe().subscription_id();
  // A third quality would be a third encode of every frame.
  ASSERT_TRUE(b->request(jpeg_subscription(82), &resp).is_ok());
  EXPECT_NE(v1::RESULT_CODE_OK, resp.result().code());
  EXPECT_EQ("subscribe.jpeg_quality", resp.result().field());
  EXPECT_NE(std::string::npos, resp.result().message().find("80, 81")) << resp.result().message();
  // A quality in use is shared: no new encoding.
  ASSERT_TRUE(b->request(jpeg_subscription(80), &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_OK, resp.result().code()) << resp.result().message();
  // Once 81 is given up, 82 has its place.
  v1::Request u;
  u.mutable_unsubscribe()->set_subscription_id(q81);
  ASSERT_TRUE(a->request(u, &resp).is_ok());
  ASSERT_TRUE(b->request(jpeg_subscription(82), &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_OK, resp.result().code()) << resp.result().message();
}

TEST(Hardening, ARefusedSnapshotNamesTheSnapshotInItsText) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto c = RawClient::connect(t->port);
  ASSERT_TRUE(c);
  v1::HelloReply hr;
  ASSERT_TRUE(c->hello(&hr).is_ok());
  v1::Request r;
  r.mutable_snapshot()->set_stream(protocol::to_proto(protocol::StreamKind::kDisparity));
  r.mutable_snapshot()->set_codec(protocol::to_proto(protocol::Codec::kJpeg));
  v1::Response resp;
  ASSERT_TRUE(c->request(r, &resp).is_ok());
  EXPECT_NE(v1::RESULT_CODE_OK, resp.result().code());
  EXPECT_EQ("snapshot.codec", resp.result().field());
  EXPECT_EQ(std::string::npos, resp.result().message().find("subscribe.")) << resp.result().message();
  EXPECT_NE(std::string::npos, resp.result().message().find("snapshot.codec")) << resp.result().message();
}

// --- The log -------------------------------------------------------------------------

TEST(Hardening, LogEscapeKeepsCharactersAndEscapesControlsAndStrayBytes) {
  EXPECT_EQ("plain \xc3\xa9t\xc3\xa9", device::log_escape("plain \xc3\xa9t\xc3\xa9"));
  EXPECT_EQ("a\\nb\\x1b[31m\\xff\\r\\t\\\\", device::log_escape("a\nb\x1b[31m\xff\r\t\\"));
}

// Captures the default logger's lines through the escaping formatter, with a
// tight rate for peer-caused lines; restores both at the end.
class CapturedLog {
 public:
  CapturedLog(double per_s, double burst)
      : previous_(spdlog::default_logger()), previous_rate_(device::peer_log_limiter().rate()) {
    auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(out_);
    auto logger = std::make_shared<spdlog::logger>("captured", sink);
    logger->set_formatter(device::make_escaping_formatter("%l %v"));
    logger->set_level(spdlog::level::info);
    spdlog::set_default_logger(logger);
    device::peer_log_limiter().set_rate(per_s, burst);
  }
  ~CapturedLog() {
    spdlog::set_default_logger(previous_);
    device::peer_log_limiter().set_rate(previous_rate_.per_s, previous_rate_.burst);
  }
  std::vector<std::string> lines() {
    spdlog::default_logger()->flush();
    std::vector<std::string> v;
    std::istringstream in(out_.str());
    for (std::string l; std::getline(in, l);) v.push_back(l);
    return v;
  }

 private:
  std::ostringstream out_;
  std::shared_ptr<spdlog::logger> previous_;
  device::LogRateLimiter::Rate previous_rate_;
};

TEST(Hardening, TheLogRateLimiterSaysItsRateAndRefillsOnAChange) {
  device::LogRateLimiter l(0.0, 2.0);  // no refill: two lines, then none
  EXPECT_EQ(0.0, l.rate().per_s);
  EXPECT_EQ(2.0, l.rate().burst);
  std::uint64_t suppressed = 0;
  EXPECT_TRUE(l.admit(&suppressed));
  EXPECT_TRUE(l.admit(&suppressed));
  EXPECT_FALSE(l.admit(&suppressed));
  EXPECT_FALSE(l.admit(&suppressed));
  l.set_rate(0.0, 1.0);  // a full bucket of the new size; the refused lines reported once
  EXPECT_EQ(1.0, l.rate().burst);
  EXPECT_TRUE(l.admit(&suppressed));
  EXPECT_EQ(2u, suppressed);
  EXPECT_FALSE(l.admit(&suppressed));
  // The process's limiter starts at (and every test here leaves it at) its default.
  EXPECT_EQ(device::kPeerLogRate.per_s, device::peer_log_limiter().rate().per_s);
  EXPECT_EQ(device::kPeerLogRate.burst, device::peer_log_limiter().rate().burst);
}

TEST(Hardening, RefusedPathsNeitherForgeLogLinesNorFloodTheLog) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  CapturedLog log(1, 20);
  auto c = RawClient::connect(t->port);
  ASSERT_TRUE(c);
  v1::HelloReply hr;
  ASSERT_TRUE(c->hello(&hr).is_ok());
  const auto t0 = std::chrono::steady_clock::now();
  v1::Request forged;
  forged.mutable_set_config()->mutable_update_mask()->add_paths("x\nerror FORGED line");
  const int n = 200;
  for (int i = 0; i < n; ++i) {
    std::string msg;
    ASSERT_TRUE(raw_response(*c, forged, static_cast<std::uint64_t>(i + 1), &msg).is_ok());
  }
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Once the rate lets a line through again, it says how many were left out.
  ASSERT_TRUE(eventually([&] {
    auto again = RawClient::connect(t->port);
    v1::HelloReply r;
    if (again) (void)again->hello(&r);
    for (const auto& l : log.lines())
      if (l.find("suppressed") != std::string::npos) return true;
    return false;
  }));
  int refused = 0;
  for (const auto& l : log.lines()) {
    EXPECT_NE(0u, l.rfind("error FORGED", 0)) << l;
    if (l.find("set_config refused") != std::string::npos) {
      ++refused;
      EXPECT_NE(std::string::npos, l.find("x\\nerror FORGED")) << l;
    }
  }
  EXPECT_GE(refused, 1);
  EXPECT_LE(refused, 20 + static_cast<int>(elapsed_s) + 1) << n << " refusals in " << elapsed_s << " s";
}

// A peer that says nothing after its HELLO and never closes. When the device ends
// the connection (here: it stops), the GOODBYE and the half close reach the peer's
// kernel at once, and once the peer has acknowledged them the device closes without
// waiting for the peer's end. Without that, the reader of such a peer would see the
// closing only at the end of the close linger (2 s), so stop(), which waits 1.5 s,
// would cut it and log the cut.
TEST(Hardening, StopDoesNotWaitForASilentPeerThatHasEverything) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto silent = RawClient::connect(t->port);
  ASSERT_TRUE(silent);
  v1::HelloReply hr;
  ASSERT_TRUE(silent->hello(&hr).is_ok());
  ASSERT_EQ(v1::RESULT_CODE_OK, hr.result().code()) << hr.result().message();
  ASSERT_TRUE(eventually([&] { return t->svc->statistics().connections.size() == 1; }));
  std::vector<std::string> lines;
  {
    CapturedLog log(1e9, 1e9);
    t->svc->stop();
    lines = log.lines();
  }
  bool disconnected = false;
  for (const auto& l : lines) {
    EXPECT_EQ(std::string::npos, l.find("had not ended")) << l;
    disconnected = disconnected || l.find("disconnected (session") != std::string::npos;
  }
  EXPECT_TRUE(disconnected) << "the connection did not end inside stop()";
  // And the peer has what it was told, then the end.
  protocol::Result reason;
  bool ended = false;
  ASSERT_TRUE(silent->wait_goodbye(&reason, &ended).is_ok());
  EXPECT_TRUE(ended);
  EXPECT_EQ(protocol::ResultCode::kUnavailable, reason.code);
  EXPECT_EQ("device shutting down", reason.message);
}

// --- Files ---------------------------------------------------------------------------

TEST(Hardening, StaleTemporaryFilesOfInterruptedSavesAreRemovedAtStartUp) {
  TempDir dir;
  const std::vector<std::string> stale = {".config.json.0123456789ab.tmp", ".config.last-good.json.abcdef012345.tmp"};
  const std::vector<std::string> kept = {"unrelated.tmp", ".config.json.notes", ".config.json.0123456789ab.tmp.keep",
                                         ".other.json.0123456789ab.tmp"};
  for (const auto& n : stale) write_text(dir.file(n), "{");
  for (const auto& n : kept) write_text(dir.file(n), "{");
  device::ConfigStore store(dir.path());
  store.load();
  for (const auto& n : stale) EXPECT_FALSE(exists(dir.file(n))) << n;
  for (const auto& n : kept) EXPECT_TRUE(exists(dir.file(n))) << n;
  bool said = false;
  for (const auto& w : store.load_warnings()) said = said || w.find("removed 2 temporary files") != std::string::npos;
  EXPECT_TRUE(said);
}

TEST(Hardening, ASymbolicLinkAsConfigJsonIsNotFollowed) {
  TempDir dir;
  write_text(dir.file("elsewhere"), "S3CRET: the bytes of a file nobody may read over the network");
  ASSERT_EQ(0, ::symlink(dir.file("elsewhere").c_str(), dir.file("config.json").c_str()));
  ServiceConfig c;
  c.config_dir = dir.path();
  auto t = TestService::start(std::move(c));
  ASSERT_TRUE(t);
  const std::string origin = t->svc->info().config_origin;
  EXPECT_EQ(std::string::npos, origin.find("S3CRET")) << origin;
  EXPECT_NE(std::string::npos, origin.find("symbolic link")) << origin;
  EXPECT_EQ("S3CRET: the bytes of a file nobody may read over the network", read_text(dir.file("elsewhere")));
}

TEST(Hardening, AFifoAsConfigJsonIsRefusedWithoutBlocking) {
  TempDir dir;
  ASSERT_EQ(0, ::mkfifo(dir.file("config.json").c_str(), 0600));
  device::ConfigStore store(dir.path());
  auto loading = std::async(std::launch::async, [&store] { store.load(); });
  ASSERT_EQ(std::future_status::ready, loading.wait_for(std::chrono::seconds(20))) << "load() blocks on a FIFO";
  EXPECT_NE(std::string::npos, store.origin().find("a FIFO, not a regular file")) << store.origin();
}

// --- Refusals say what was sent ----------------------------------------------------------

TEST(Hardening, RefusalsQuoteTheValueAsItWasSent) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto c = RawClient::connect(t->port);
  ASSERT_TRUE(c);
  v1::HelloReply hr;
  ASSERT_TRUE(c->hello(&hr).is_ok());
  v1::Response resp;
  // A uint32 beyond what the device holds was reported as 1073741824.
  v1::Request huge;
  huge.mutable_set_config()->mutable_update_mask()->add_paths("decomposition.levels");
  huge.mutable_set_config()->mutable_config()->mutable_decomposition()->set_levels(4294967295u);
  ASSERT_TRUE(c->request(huge, &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_INVALID_ARGUMENT, resp.result().code()) << resp.result().message();
  EXPECT_EQ("decomposition.levels", resp.result().field());
  EXPECT_NE(std::string::npos, resp.result().message().find("= 4294967295 is out of range")) << resp.result().message();
  // So does the text form depthcue-ctl sends it from.
  protocol::ConfigUpdate u;
  const Status parsed = protocol::parse_assignment("decomposition.levels=4294967295", &u);
  EXPECT_FALSE(parsed.is_ok());
  EXPECT_NE(std::string::npos, parsed.message().find("= 4294967295 is out of range")) << parsed.message();
  // Just above a bound: "= 1 is out of range [0, 1]" said nothing.
  ASSERT_TRUE(c->request(set_request({"decomposition.refinement_epsilon=1.0000001"}), &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_INVALID_ARGUMENT, resp.result().code());
  EXPECT_NE(std::string::npos, resp.result().message().find("= 1.0000001 is out of range [0, 1]"))
      << resp.result().message();
}

// --- Statistics -----------------------------------------------------------------------

TEST(Hardening, AFrameSharedByManyQueuesIsCountedOnceInTheQueueBytes) {
  device::StreamHub hub;
  std::vector<std::shared_ptr<device::Subscription>> subs;
  protocol::SubscribeOptions o;
  o.queue_depth = 2;
  ASSERT_TRUE(protocol::normalise(&o).is_ok());
  for (std::uint32_t i = 1; i <= 10; ++i) {
    subs.push_back(std::make_shared<device::Subscription>(i, o, nullptr, nullptr, hub.accounting()));
    hub.add(subs.back());
  }
  auto f = std::make_shared<device::OutputFrame>();
  f->payload.assign(1000, 7);
  hub.publish({{subs[0]->key(), f}}, std::chrono::steady_clock::now());
  EXPECT_EQ(1000u, hub.accounting()->bytes.load());  // one frame in memory, ten references
  EXPECT_EQ(1000u, hub.accounting()->max_bytes.load());
  device::OutputFramePtr got;
  for (int i = 0; i < 9; ++i) ASSERT_TRUE(subs[static_cast<std::size_t>(i)]->take(&got));
  EXPECT_EQ(1000u, hub.accounting()->bytes.load());  // the last queue still holds it
  ASSERT_TRUE(subs[9]->take(&got));
  EXPECT_EQ(0u, hub.accounting()->bytes.load());
}

}  // namespace
}  // namespace depthcue::testing
