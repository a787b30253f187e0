// Authenticated control with roles (docs/SECURITY.md), against a real in-process
// depthcued on loopback: what a connection without credentials, a viewer and an
// installer may do, refused credentials, a replayed handshake, the throttle of
// failed attempts, the slots of the roles, rotation without a restart, a
// credentials file others may read, the access of each listener, and the same
// through the C ABI.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdlib>

#include "depthcue/device/authentication.h"
#include "depthcue/host/depthcue_c.h"
#include "depthcue/host/device.h"
#include "depthcue/protocol/auth.h"
#include "service_fixture.h"

namespace depthcue::testing {
namespace {

using protocol::Role;

struct Keys {
  protocol::Credential viewer, installer;
};

// A store with one viewer and one installer key; each also as a client's file.
Keys provision(const TempDir& dir) {
  Keys k;
  EXPECT_TRUE(protocol::make_credential(Role::kViewer, "rear-display", &k.viewer).is_ok());
  EXPECT_TRUE(protocol::make_credential(Role::kInstaller, "technician", &k.installer).is_ok());
  EXPECT_TRUE(protocol::write_credentials_file(dir.file("credentials"), {k.viewer, k.installer}, "test store").is_ok());
  EXPECT_TRUE(protocol::write_credentials_file(dir.file("viewer.cred"), {k.viewer}, "").is_ok());
  EXPECT_TRUE(protocol::write_credentials_file(dir.file("installer.cred"), {k.installer}, "").is_ok());
  return k;
}

// A service whose loopback listener needs credentials (as every other listener does by default).
std::unique_ptr<TestService> secured(const TempDir& dir, std::function<void(device::ServiceOptions&)> more = {}) {
  ServiceConfig cfg;
  cfg.adjust = [&dir, more](device::ServiceOptions& o) {
    o.server.access = device::AccessPolicy::kRequired;
    o.credentials_file = dir.file("credentials");
    if (more) more(o);
  };
  return TestService::start(std::move(cfg));
}

std::unique_ptr<host::Device> connect(const TestService& t, const std::optional<protocol::Credential>& cred,
                                      Status* s) {
  host::ConnectOptions o;
  o.reconnect = false;
  o.credentials = cred;
  return host::Device::connect(t.uri, o, s);
}

// The handshake by hand. `replay_proof` (if not empty) is sent instead of the
// right proof; *hello_out / *proof_out receive what was sent.
struct RawAuth {
  v1::HelloReply reply;
  std::string device_nonce;
  std::string proof_sent;
  bool challenged = false;
  protocol::Result goodbye;
};
Status raw_authenticate(RawClient& c, const protocol::Credential& cred, const std::string& client_nonce,
                        const std::string& replay_proof, RawAuth* out) {
  v1::Hello h;
  h.set_protocol_major(protocol::kProtocolMajor);
  h.set_protocol_minor(protocol::kProtocolMinor);
  h.set_client_name("raw auth client");
  h.mutable_auth()->set_key_id(cred.key_id);
  h.mutable_auth()->set_client_nonce(client_nonce);
  Status s = c.send(protocol::MessageType::kHello, h.SerializeAsString());
  if (!s.is_ok()) return s;
  RawClient::Record r;
  bool closed = false;
  s = c.read(&r, milliseconds(5000), &closed);
  if (!s.is_ok() || closed) return s.is_ok() ? Status(StatusCode::kIoError, "closed") : s;
  if (r.header.type == protocol::MessageType::kAuthChallenge) {
    out->challenged = true;
    v1::AuthChallenge ch;
    EXPECT_TRUE(ch.ParseFromString(r.message));
    out->device_nonce = ch.device_nonce();
    EXPECT_EQ(protocol::kNonceBytes, out->device_nonce.size());
    v1::AuthResponse ar;
    out->proof_sent = replay_proof.empty() ? protocol::auth_proof(cred.secret, protocol::ProofSide::kClient, cred.key_id,
                                                               client_nonce, ch.device_nonce(), ch.session_id())
                                           : replay_proof;
    ar.set_client_proof(out->proof_sent);
    s = c.send(protocol::MessageType::kAuthResponse, ar.SerializeAsString());
    if (!s.is_ok()) return s;
    s = c.read(&r, milliseconds(5000), &closed);
    if (!s.is_ok() || closed) return s.is_ok() ? Status(StatusCode::kIoError, "closed") : s;
  }
  if (r.header.type != protocol::MessageType::kHelloReply)
    return {StatusCode::kBadFormat, std::string("got ") + protocol::to_string(r.header.type)};
  out->reply.ParseFromString(r.message);
  return Status::ok();
}

std::string nonce() {
  std::string n;
  EXPECT_TRUE(protocol::random_bytes(protocol::kNonceBytes, &n).is_ok());
  return n;
}

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(Auth, WithoutCredentialsAConnectionMayDoNothingAndNothingChanges) {
  TempDir dir;
  const Keys keys = provision(dir);
  auto t = secured(dir);
  ASSERT_TRUE(t);
  auto c = RawClient::connect(t->port);
  ASSERT_TRUE(c);
  v1::HelloReply hr;
  ASSERT_TRUE(c->hello(&hr).is_ok());
  ASSERT_EQ(v1::RESULT_CODE_OK, hr.result().code()) << hr.result().message();
  EXPECT_EQ("none", hr.role());
  EXPECT_TRUE(hr.credentials_required());
  EXPECT_EQ("", hr.identity().serial()) << "no serial number for a connection without a role";
  EXPECT_EQ("", hr.identity().firmware_version());
  EXPECT_FALSE(hr.identity().model().empty());

  const auto before = t->svc->config().current();
  v1::Response resp;
  ASSERT_TRUE(c->request(set_request({"focus.distance_m=3"}), &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_PERMISSION_DENIED, resp.result().code());
  EXPECT_TRUE(has(resp.result().message(), "set_config needs role installer; this connection is unauthenticated"))
      << resp.result().message();
  v1::Request save;
  save.mutable_save_config();
  ASSERT_TRUE(c->request(save, &resp).is_ok());
  EXPECT_TRUE(has(resp.result().message(), "save_config needs role installer")) << resp.result().message();
  v1::Request reset;
  reset.mutable_reset_config();
  ASSERT_TRUE(c->request(reset, &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_PERMISSION_DENIED, resp.result().code());
  v1::Request info;
  info.mutable_get_info();
  ASSERT_TRUE(c->request(info, &resp).is_ok());
  EXPECT_TRUE(has(resp.result().message(), "get_info needs role viewer")) << resp.result().message();
  EXPECT_FALSE(resp.has_get_info());
  ASSERT_TRUE(c->request(subscribe_request(protocol::StreamKind::kEnhanced, protocol::Codec::kRaw), &resp).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_PERMISSION_DENIED, resp.result().code());
  const auto after = t->svc->config().current();
  EXPECT_EQ(before->generation, after->generation) << "nothing changed";
  EXPECT_EQ(before->config.params.focus_distance_m, after->config.params.focus_distance_m);

  // An installer's change is told to connections with a role, not to this one.
  Status s;
  auto inst = connect(*t, keys.installer, &s);
  ASSERT_TRUE(inst) << s.to_string();
  ASSERT_TRUE(inst->set_focus_distance_m(4.0f).is_ok());
  std::vector<RawClient::Record> others;
  ASSERT_TRUE(c->request(info, &resp, &others).is_ok());
  for (const auto& r : others) EXPECT_NE(protocol::MessageType::kEvent, r.header.type) << "an event reached it";
}

TEST(Auth, AViewerMayWatchButNotChange) {
  TempDir dir;
  const Keys keys = provision(dir);
  auto t = secured(dir);
  ASSERT_TRUE(t);
  Status s;
  host::ConnectOptions o;
  o.reconnect = false;
  o.credentials_file = dir.file("viewer.cred");
  auto v = host::Device::connect(t->uri, o, &s);
  ASSERT_TRUE(v) << s.to_string();
  EXPECT_EQ(Role::kViewer, v->role());
  EXPECT_FALSE(v->info().identity.serial.empty()) << "a viewer is told the identity";
  protocol::Statistics st;
  EXPECT_TRUE(v->get_statistics(&st).is_ok());
  protocol::DeviceConfig c;
  EXPECT_TRUE(v->get_config(&c).is_ok());
  host::Frame f;
  EXPECT_TRUE(v->snapshot(protocol::StreamKind::kEnhanced, protocol::Codec::kRaw, &f).is_ok());
  const auto gen = t->svc->config().current()->generation;
  s = v->set_focus_distance_m(3.0f);
  EXPECT_EQ(StatusCode::kPermissionDenied, s.code());
  EXPECT_TRUE(has(s.message(), "set_config needs role installer; this connection is viewer")) << s.message();
  EXPECT_EQ(StatusCode::kPermissionDenied, v->save().code());
  EXPECT_EQ(StatusCode::kPermissionDenied, v->reset().code());
  EXPECT_EQ(StatusCode::kPermissionDenied, v->clear_calibration().code()) << "the calibration is the installer's";
  EXPECT_EQ(gen, t->svc->config().current()->generation);
  EXPECT_EQ(host::ConnectionState::kConnected, v->state()) << "a refusal does not end the connection";

  auto i = connect(*t, keys.installer, &s);
  ASSERT_TRUE(i) << s.to_string();
  EXPECT_EQ(Role::kInstaller, i->role());
  EXPECT_TRUE(i->set_focus_distance_m(3.0f).is_ok());
  EXPECT_FLOAT_EQ(3.0f, t->svc->config().current()->config.params.focus_distance_m);
}

TEST(Auth, AWrongSecretOrAnUnknownKeyIsRefusedAtTheHandshake) {
  TempDir dir;
  Keys keys = provision(dir);
  auto t = secured(dir);
  ASSERT_TRUE(t);
  protocol::Credential wrong = keys.installer;
  wrong.secret[0] ^= 1;
  Status s;
  EXPECT_FALSE(connect(*t, wrong, &s));
  EXPECT_EQ(StatusCode::kPermissionDenied, s.code()) << s.to_string();
  EXPECT_TRUE(has(s.message(), "credentials refused: key technician")) << s.message();
  protocol::Credential unknown;
  ASSERT_TRUE(protocol::make_credential(Role::kInstaller, "nobody", &unknown).is_ok());
  EXPECT_FALSE(connect(*t, unknown, &s));
  EXPECT_EQ(StatusCode::kPermissionDenied, s.code());
  // The same words for both: they tell a prober nothing about which keys exist.
  EXPECT_TRUE(has(s.message(), "is unknown to this device or the proof does not match its secret")) << s.message();
  // The device proves the secret too, for the role it grants.
  auto c = RawClient::connect(t->port);
  RawAuth a;
  const std::string cn = nonce();
  ASSERT_TRUE(raw_authenticate(*c, keys.installer, cn, "", &a).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_OK, a.reply.result().code()) << a.reply.result().message();
  EXPECT_EQ("installer", a.reply.role());
  EXPECT_TRUE(protocol::proofs_equal(a.reply.device_proof(),
                                  protocol::auth_proof(keys.installer.secret, protocol::ProofSide::kDevice, "technician",
                                                    cn, a.device_nonce, a.reply.session_id(), "installer")));
}

TEST(Auth, AReplayedHandshakeIsRefused) {
  TempDir dir;
  const Keys keys = provision(dir);
  auto t = secured(dir);
  ASSERT_TRUE(t);
  const std::string cn = nonce();
  RawAuth first;
  auto c1 = RawClient::connect(t->port);
  ASSERT_TRUE(raw_authenticate(*c1, keys.installer, cn, "", &first).is_ok());
  ASSERT_EQ(v1::RESULT_CODE_OK, first.reply.result().code()) << first.reply.result().message();
  // An eavesdropper replays the HELLO (same key, same client nonce) and the proof it saw.
  auto c2 = RawClient::connect(t->port);
  RawAuth replay;
  ASSERT_TRUE(raw_authenticate(*c2, keys.installer, cn, first.proof_sent, &replay).is_ok());
  ASSERT_TRUE(replay.challenged);
  EXPECT_NE(first.device_nonce, replay.device_nonce) << "every connection gets a fresh device nonce";
  EXPECT_EQ(v1::RESULT_CODE_PERMISSION_DENIED, replay.reply.result().code());
  EXPECT_EQ("none", replay.reply.role());
  EXPECT_TRUE(has(replay.reply.result().message(), "credentials refused")) << replay.reply.result().message();
  protocol::Result reason;
  bool ended = false;
  ASSERT_TRUE(c2->wait_goodbye(&reason, &ended).is_ok());
  EXPECT_EQ(protocol::ResultCode::kPermissionDenied, reason.code);
  EXPECT_TRUE(ended) << "the device closes a connection whose credentials it refused";
}

TEST(Auth, FailedAttemptsFromOnePeerAreHeldBackOthersAreNot) {
  TempDir dir;
  Keys keys = provision(dir);
  auto t = secured(dir, [](device::ServiceOptions& o) {
    o.server.auth.free_failures = 2;
    o.server.auth.first_backoff = std::chrono::minutes(10);  // far beyond the test: no clock in the assertions
  });
  ASSERT_TRUE(t);
  protocol::Credential wrong = keys.installer;
  wrong.secret[5] ^= 0x40;
  Status s;
  for (int i = 0; i < 3; ++i) {
    EXPECT_FALSE(connect(*t, wrong, &s));
    EXPECT_TRUE(has(s.message(), "credentials refused")) << i << ": " << s.message();
  }
  // The third failure is beyond the free ones: now even the right secret waits.
  EXPECT_FALSE(connect(*t, keys.installer, &s));
  EXPECT_EQ(StatusCode::kPermissionDenied, s.code());
  EXPECT_TRUE(has(s.message(), "authentication from 127.0.0.1 is held back after 3 failed attempts")) << s.message();
  // Another address is not held back.
  auto other = RawClient::connect_from("127.0.0.2", t->port);
  ASSERT_TRUE(other);
  RawAuth a;
  ASSERT_TRUE(raw_authenticate(*other, keys.installer, nonce(), "", &a).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_OK, a.reply.result().code()) << a.reply.result().message();
  // A connection without credentials is not an attempt: it still gets in (with no role).
  auto plain = RawClient::connect(t->port);
  v1::HelloReply hr;
  ASSERT_TRUE(plain->hello(&hr).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_OK, hr.result().code());
  EXPECT_EQ("none", hr.role());
}

TEST(AuthThrottle, TheWaitDoublesUpToItsLimitAndASuccessClearsIt) {
  auto now = std::chrono::steady_clock::time_point{} + std::chrono::hours(1);
  device::AuthLimits l;
  l.free_failures = 1;
  l.first_backoff = milliseconds(1000);
  l.max_backoff = milliseconds(3000);
  l.max_peers = 2;
  device::AuthThrottle th(l, [&] { return now; });
  EXPECT_TRUE(th.check("a").is_ok());
  th.failed("a");
  EXPECT_TRUE(th.check("a").is_ok()) << "the first failure is free";
  th.failed("a");  // 2: 1 s
  EXPECT_FALSE(th.check("a").is_ok());
  now += milliseconds(999);
  EXPECT_FALSE(th.check("a").is_ok());
  now += milliseconds(1);
  EXPECT_TRUE(th.check("a").is_ok());
  th.failed("a");  // 3: 2 s
  now += milliseconds(1999);
  EXPECT_FALSE(th.check("a").is_ok());
  now += milliseconds(1);
  EXPECT_TRUE(th.check("a").is_ok());
  th.failed("a");  // 4: 4 s, capped at 3 s
  now += milliseconds(3000);
  EXPECT_TRUE(th.check("a").is_ok());
  EXPECT_EQ(4, th.failures("a"));
  th.succeeded("a");
  EXPECT_EQ(0, th.failures("a"));
  // Bounded memory: the least recently failed peer is forgotten first.
  th.failed("b");
  th.failed("c");
  th.failed("d");
  EXPECT_EQ(0, th.failures("b"));
  EXPECT_EQ(1, th.failures("c"));
  EXPECT_EQ(1, th.failures("d"));
}

TEST(Auth, ViewersAndInstallersCannotTakeEachOthersSlots) {
  TempDir dir;
  const Keys keys = provision(dir);
  auto t = secured(dir, [](device::ServiceOptions& o) {
    o.server.max_connections = 4;
    o.server.reserved_slots = {{"installer", 1}, {"viewer", 1}};
  });
  ASSERT_TRUE(t);
  Status s;
  std::vector<std::unique_ptr<host::Device>> viewers;
  for (int i = 0; i < 3; ++i) {  // its reserved slot and the two shared ones
    viewers.push_back(connect(*t, keys.viewer, &s));
    ASSERT_TRUE(viewers.back()) << i << ": " << s.to_string();
  }
  EXPECT_FALSE(connect(*t, keys.viewer, &s)) << "a fourth viewer would take the installer's slot";
  EXPECT_TRUE(has(s.message(), "for role viewer")) << s.message();
  auto unauthenticated = RawClient::connect(t->port);
  v1::HelloReply hr;
  ASSERT_TRUE(unauthenticated->hello(&hr).is_ok());
  EXPECT_EQ(v1::RESULT_CODE_RESOURCE_EXHAUSTED, hr.result().code()) << "the unreserved slots are taken";
  auto installer = connect(*t, keys.installer, &s);
  ASSERT_TRUE(installer) << "the installer's slot was kept: " << s.to_string();
  EXPECT_TRUE(installer->set_focus_distance_m(2.5f).is_ok());
}

TEST(Auth, RotatedAndRevokedCredentialsApplyWithoutARestart) {
  TempDir dir;
  Keys keys = provision(dir);
  auto t = secured(dir);
  ASSERT_TRUE(t);
  Status s;
  ASSERT_TRUE(connect(*t, keys.installer, &s)) << s.to_string();
  protocol::Credential rotated;
  ASSERT_TRUE(protocol::make_credential(Role::kInstaller, "technician", &rotated).is_ok());
  ASSERT_TRUE(protocol::write_credentials_file(dir.file("credentials"), {keys.viewer, rotated}, "").is_ok());
  EXPECT_FALSE(connect(*t, keys.installer, &s)) << "the old secret";
  EXPECT_EQ(StatusCode::kPermissionDenied, s.code());
  EXPECT_TRUE(connect(*t, rotated, &s)) << s.to_string();
  ASSERT_TRUE(protocol::write_credentials_file(dir.file("credentials"), {rotated}, "").is_ok());
  EXPECT_FALSE(connect(*t, keys.viewer, &s)) << "revoked";
  // A store that others may read accepts nobody until it is fixed.
  ASSERT_EQ(0, ::chmod(dir.file("credentials").c_str(), 0644));
  EXPECT_FALSE(connect(*t, rotated, &s));
  ASSERT_EQ(0, ::chmod(dir.file("credentials").c_str(), 0600));
  EXPECT_TRUE(connect(*t, rotated, &s)) << s.to_string();
}

TEST(Auth, ACredentialsFileOthersMayReadStopsTheStart) {
  TempDir dir;
  provision(dir);
  ASSERT_EQ(0, ::chmod(dir.file("credentials").c_str(), 0640));
  device::ServiceOptions o;
  o.listen = "tcp://127.0.0.1:0";
  o.discovery_port = -1;
  o.backend = Backend::kCpu;
  o.credentials_file = dir.file("credentials");
  capture::TestPatternConfig tp;
  tp.width = 64;
  tp.height = 48;
  Status s;
  auto svc = device::Service::create(o, std::make_unique<capture::TestPatternSource>(tp), &s);
  EXPECT_FALSE(svc);
  EXPECT_EQ(StatusCode::kPermissionDenied, s.code()) << s.to_string();
  EXPECT_TRUE(has(s.message(), "mode 0640")) << s.message();
  EXPECT_TRUE(has(s.message(), "chmod 600 " + dir.file("credentials"))) << s.message();
  // And the client's side: a credentials file others may read is not used.
  ASSERT_EQ(0, ::chmod(dir.file("viewer.cred").c_str(), 0644));
  host::ConnectOptions co;
  co.credentials_file = dir.file("viewer.cred");
  EXPECT_FALSE(host::Device::connect("tcp://127.0.0.1:1", co, &s));
  EXPECT_EQ(StatusCode::kPermissionDenied, s.code());
  EXPECT_TRUE(has(s.message(), "credentials: " + dir.file("viewer.cred"))) << s.message();
}

TEST(Auth, LoopbackListenersAreOpenEveryOtherNeedsCredentials) {
  // By default (AccessPolicy::kOpenOnLoopback): 127.0.0.1 is open.
  auto open = TestService::start();
  ASSERT_TRUE(open);
  auto c = RawClient::connect(open->port);
  v1::HelloReply hr;
  ASSERT_TRUE(c->hello(&hr).is_ok());
  EXPECT_EQ("installer", hr.role());
  EXPECT_FALSE(hr.credentials_required());
  EXPECT_FALSE(hr.identity().serial().empty());
  // Listening on every address needs credentials, also from a peer that comes over loopback.
  ServiceConfig cfg;
  cfg.adjust = [](device::ServiceOptions& o) { o.listen = "tcp://0.0.0.0:0"; };
  auto any = TestService::start(std::move(cfg));
  ASSERT_TRUE(any);
  auto c2 = RawClient::connect(any->port);
  ASSERT_TRUE(c2);
  ASSERT_TRUE(c2->hello(&hr).is_ok());
  EXPECT_EQ("none", hr.role());
  EXPECT_TRUE(hr.credentials_required());
  bool noted = false;
  for (const auto& n : any->svc->notes()) noted = noted || has(n, "credentials required");
  EXPECT_TRUE(noted);
  // --allow-unauthenticated (kOpen): every listener open.
  ServiceConfig cfg2;
  cfg2.adjust = [](device::ServiceOptions& o) {
    o.listen = "tcp://0.0.0.0:0";
    o.server.access = device::AccessPolicy::kOpen;
  };
  auto all = TestService::start(std::move(cfg2));
  ASSERT_TRUE(all);
  auto c3 = RawClient::connect(all->port);
  ASSERT_TRUE(c3->hello(&hr).is_ok());
  EXPECT_EQ("installer", hr.role());
  EXPECT_TRUE(device::is_loopback_host("127.0.0.2"));
  EXPECT_TRUE(device::is_loopback_host("::1"));
  EXPECT_FALSE(device::is_loopback_host("0.0.0.0"));
  EXPECT_FALSE(device::is_loopback_host("::"));
  EXPECT_FALSE(device::is_loopback_host("192.168.1.20"));
}

TEST(Auth, TheCAbiTakesCredentials) {
  TempDir dir;
  provision(dir);
  auto t = secured(dir);
  ASSERT_TRUE(t);
  depthcue_device* d = nullptr;
  ASSERT_EQ(DEPTHCUE_OK, depthcue_connect(t->uri.c_str(), &d)) << depthcue_last_error();
  EXPECT_STREQ("none", depthcue_role(d));
  EXPECT_EQ(DEPTHCUE_PERMISSION_DENIED, depthcue_set_focus_distance_m(d, 3.0f));
  EXPECT_TRUE(has(depthcue_last_error(), "set_config needs role installer")) << depthcue_last_error();
  depthcue_disconnect(d);
  ::setenv("DEPTHCUE_CREDENTIALS", dir.file("viewer.cred").c_str(), 1);
  ASSERT_EQ(DEPTHCUE_OK, depthcue_connect_with_credentials(t->uri.c_str(), nullptr, &d)) << depthcue_last_error();
  ::unsetenv("DEPTHCUE_CREDENTIALS");
  EXPECT_STREQ("viewer", depthcue_role(d));
  EXPECT_EQ(DEPTHCUE_PERMISSION_DENIED, depthcue_save(d));
  EXPECT_TRUE(has(depthcue_last_error(), "this connection is viewer")) << depthcue_last_error();
  depthcue_disconnect(d);
  ASSERT_EQ(DEPTHCUE_OK, depthcue_connect_with_credentials(t->uri.c_str(), dir.file("installer.cred").c_str(), &d))
      << depthcue_last_error();
  EXPECT_STREQ("installer", depthcue_role(d));
  EXPECT_EQ(DEPTHCUE_OK, depthcue_set_focus_distance_m(d, 3.5f)) << depthcue_last_error();
  depthcue_disconnect(d);
  EXPECT_FLOAT_EQ(3.5f, t->svc->config().current()->config.params.focus_distance_m);
  ::chmod(dir.file("installer.cred").c_str(), 0604);
  EXPECT_EQ(DEPTHCUE_PERMISSION_DENIED,
            depthcue_connect_with_credentials(t->uri.c_str(), dir.file("installer.cred").c_str(), &d));
  EXPECT_EQ(nullptr, d);
}

}  // namespace
}  // namespace depthcue::testing
