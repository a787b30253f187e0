// Authenticated control end to end (docs/SECURITY.md): depthcue-ctl provisions
// credentials, a real depthcued listening on every address (0.0.0.0) reads them,
// and depthcue-ctl without credentials, with a viewer's and with an installer's
// (by --credentials and by DEPTHCUE_CREDENTIALS) connects over loopback.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <nlohmann/json.hpp>

#include "depthcue/protocol/adapter.h"
#include "process.h"

namespace depthcue::testing {
namespace {

using nlohmann::json;

const std::string kCtl = DEPTHCUE_CTL_PATH;
const std::string kDaemon = DEPTHCUED_PATH;

RunResult run_env(const std::vector<std::string>& args, const TempDir& dir, const std::vector<std::string>& env) {
  static int n = 0;
  const std::string o = dir.file("auth-run" + std::to_string(++n) + ".out");
  const std::string e = dir.file("auth-run" + std::to_string(n) + ".err");
  ChildProcess p;
  RunResult r;
  if (!p.start(args, o, e, env)) return r;
  r.status = p.wait(std::chrono::milliseconds(30000));
  r.out = read_text(o);
  r.err = read_text(e);
  return r;
}

mode_t mode_of(const std::string& path) {
  struct stat st {};
  ::stat(path.c_str(), &st);
  return st.st_mode & 07777;
}

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// depthcued on a listen address of the test's choosing; the ready file's control_uri.
class AuthDaemon {
 public:
  bool start(const TempDir& dir, const std::vector<std::string>& extra) {
    ready_ = dir.file("auth-ready.json");
    log_ = dir.file("auth-depthcued.log");
    ::unlink(ready_.c_str());
    std::vector<std::string> args = {kDaemon,           "--source",      "test-pattern", "--size", "160x120",
                                     "--fps",           "20",            "--discovery-port", "0",  "--ready-file",
                                     ready_,            "--backend",     "cpu"};
    args.insert(args.end(), extra.begin(), extra.end());
    if (!p_.start(args, dir.file("auth-depthcued.out"), log_)) return false;
    if (!eventually([&] { return exists(ready_) || p_.wait(milliseconds(0)) >= 0; }, milliseconds(20000)))
      return false;
    if (!exists(ready_)) return false;
    const std::string j = read_text(ready_);
    const auto a = j.find("\"control_uri\": \"") + 16;
    uri_ = j.substr(a, j.find('"', a) - a);
    return true;
  }
  int stop() {
    p_.signal(SIGTERM);
    return p_.wait(milliseconds(15000));
  }
  int wait_exit() { return p_.wait(milliseconds(20000)); }
  const std::string& uri() const { return uri_; }
  std::string log() const { return read_text(log_); }

 private:
  ChildProcess p_;
  std::string ready_, log_, uri_;
};

TEST(CtlAuth, EveryAddressButLoopbackNeedsCredentials) {
  TempDir dir;
  const std::string cfg = dir.file("cfg"), store = dir.file("cfg") + "/credentials";
  ASSERT_EQ(0, ::mkdir(cfg.c_str(), 0755));
  // Provisioned with depthcue-ctl, on the device's store.
  RunResult r = run({kCtl, "credentials", "create", "--role", "installer", "--key-id", "technician", "--out",
                     dir.file("installer.cred"), "--store", store},
                    dir);
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_TRUE(has(r.out, "created technician (role installer)")) << r.out;
  r = run({kCtl, "--json", "credentials", "create", "--role", "viewer", "--out", dir.file("viewer.cred"), "--store",
           store},
          dir);
  ASSERT_EQ(0, r.status) << r.err;
  const std::string viewer_key = json::parse(r.out)["key_id"].get<std::string>();
  EXPECT_EQ(0u, viewer_key.rfind("viewer-", 0)) << viewer_key;
  EXPECT_EQ(0600u, mode_of(store));
  EXPECT_EQ(0600u, mode_of(dir.file("installer.cred")));
  EXPECT_EQ(0600u, mode_of(dir.file("viewer.cred")));
  r = run({kCtl, "credentials", "create", "--role", "viewer", "--out", dir.file("viewer.cred"), "--store", store}, dir);
  EXPECT_EQ(5, r.status) << "an existing --out is not replaced without --force: " << r.err;
  r = run({kCtl, "credentials", "create", "--role", "admin", "--out", dir.file("x.cred"), "--store", store}, dir);
  EXPECT_EQ(2, r.status) << r.err;
  r = run({kCtl, "--json", "credentials", "list", "--store", store}, dir);
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_EQ(2u, json::parse(r.out)["credentials"].size()) << r.out;
  EXPECT_FALSE(has(r.out, "secret")) << "list shows no secrets";

  AuthDaemon d;
  ASSERT_TRUE(d.start(dir, {"--listen", "tcp://0.0.0.0:0", "--config-dir", cfg})) << d.log();
  ASSERT_EQ(0u, d.uri().find("tcp://127.0.0.1:")) << d.uri();  // the listener is 0.0.0.0; the peer comes over loopback
  EXPECT_TRUE(has(d.log(), "credentials required")) << d.log();
  EXPECT_TRUE(has(d.log(), "credentials: 2 in " + store)) << d.log();
  auto ctl = [&](std::vector<std::string> args, std::vector<std::string> env = {}) {
    std::vector<std::string> a = {kCtl, "--device", d.uri()};
    a.insert(a.end(), args.begin(), args.end());
    return run_env(a, dir, env);
  };
  std::string default_focus;
  ASSERT_TRUE(protocol::get_value_text(protocol::DeviceConfig{}, "focus.distance_m", &default_focus).is_ok());

  // Without credentials, focus 3 exits non-zero naming the role, and nothing changes.
  r = ctl({"focus", "3"});
  EXPECT_EQ(4, r.status) << r.err;
  EXPECT_TRUE(has(r.err, "depthcue-ctl: focus: set_config needs role installer; this connection is unauthenticated"))
      << r.err;
  r = ctl({"--json", "save"});
  EXPECT_EQ(4, r.status);
  EXPECT_EQ("permission_denied", json::parse(r.out)["error"]["code"]) << r.out;
  r = ctl({"info"});
  EXPECT_EQ(4, r.status);
  EXPECT_TRUE(has(r.err, "get_info needs role viewer")) << r.err;
  r = ctl({"--credentials", dir.file("installer.cred"), "get", "focus.distance_m"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_EQ(default_focus + "\n", r.out) << "the configuration stayed as it was";

  // A viewer reads and watches, and may not change.
  r = ctl({"--credentials", dir.file("viewer.cred"), "focus", "3"});
  EXPECT_EQ(4, r.status);
  EXPECT_TRUE(has(r.err, "set_config needs role installer; this connection is viewer")) << r.err;
  r = ctl({"--credentials", dir.file("viewer.cred"), "info"});
  EXPECT_EQ(0, r.status) << r.err;
  EXPECT_TRUE(has(r.out, "serial:")) << r.out;
  r = ctl({"--credentials", dir.file("viewer.cred"), "snapshot", dir.file("snap.ppm")});
  EXPECT_EQ(0, r.status) << r.err;

  // An installer changes it, by --credentials and by DEPTHCUE_CREDENTIALS.
  r = ctl({"--credentials", dir.file("installer.cred"), "focus", "3"});
  ASSERT_EQ(0, r.status) << r.err;
  r = ctl({"get", "focus.distance_m"}, {"DEPTHCUE_CREDENTIALS=" + dir.file("installer.cred")});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_EQ("3\n", r.out);
  r = ctl({"save"}, {"DEPTHCUE_CREDENTIALS=" + dir.file("installer.cred")});
  EXPECT_EQ(0, r.status) << r.err;

  // Wrong credentials: refused by the device (4); a file others may read: refused here (5).
  r = ctl({"--credentials", dir.file("installer.cred"), "calibration", "clear", "--no-save"});
  EXPECT_EQ(0, r.status) << r.err;
  ASSERT_EQ(0, ::chmod(dir.file("installer.cred").c_str(), 0644));
  r = ctl({"--credentials", dir.file("installer.cred"), "focus", "4"});
  EXPECT_EQ(5, r.status) << r.err;
  EXPECT_TRUE(has(r.err, "mode 0644")) << r.err;
  ASSERT_EQ(0, ::chmod(dir.file("installer.cred").c_str(), 0600));

  // Rotation and revocation, picked up by the running device.
  r = run({kCtl, "credentials", "rotate", "--key-id", viewer_key, "--out", dir.file("viewer2.cred"), "--store", store},
          dir);
  ASSERT_EQ(0, r.status) << r.err;
  r = ctl({"--credentials", dir.file("viewer.cred"), "stats"});
  EXPECT_EQ(4, r.status) << "the old secret: " << r.err;
  EXPECT_TRUE(has(r.err, "credentials refused")) << r.err;
  r = ctl({"--credentials", dir.file("viewer2.cred"), "stats"});
  EXPECT_EQ(0, r.status) << r.err;
  r = run({kCtl, "credentials", "revoke", "--key-id", viewer_key, "--store", store}, dir);
  ASSERT_EQ(0, r.status) << r.err;
  r = ctl({"--credentials", dir.file("viewer2.cred"), "stats"});
  EXPECT_EQ(4, r.status) << r.err;
  r = run({kCtl, "credentials", "revoke", "--key-id", viewer_key, "--store", store}, dir);
  EXPECT_EQ(2, r.status) << "no such key any more: " << r.err;
  EXPECT_EQ(0, d.stop());
}

TEST(CtlAuth, TheDaemonRefusesAStoreOthersMayRead) {
  TempDir dir;
  const std::string cfg = dir.file("cfg");
  ASSERT_EQ(0, ::mkdir(cfg.c_str(), 0755));
  RunResult r = run({kCtl, "credentials", "create", "--role", "installer", "--out", dir.file("i.cred"), "--store",
                     cfg + "/credentials"},
                    dir);
  ASSERT_EQ(0, r.status) << r.err;
  ASSERT_EQ(0, ::chmod((cfg + "/credentials").c_str(), 0644));
  AuthDaemon d;
  EXPECT_FALSE(d.start(dir, {"--listen", "tcp://127.0.0.1:0", "--config-dir", cfg}));
  EXPECT_EQ(1, d.wait_exit());
  EXPECT_TRUE(has(d.log(), "chmod 600 " + cfg + "/credentials")) << d.log();
}

TEST(CtlAuth, AllowUnauthenticatedOpensEveryListenerAndSaysSoLoudly) {
  TempDir dir;
  AuthDaemon d;
  ASSERT_TRUE(d.start(dir, {"--listen", "tcp://0.0.0.0:0", "--no-config", "--allow-unauthenticated"})) << d.log();
  RunResult r = run({kCtl, "--device", d.uri(), "focus", "3"}, dir);
  EXPECT_EQ(0, r.status) << r.err;
  EXPECT_TRUE(has(d.log(), "--allow-unauthenticated: ANY PEER THAT REACHES")) << d.log();
  EXPECT_EQ(0, d.stop());
  AuthDaemon both;
  EXPECT_FALSE(both.start(dir, {"--allow-unauthenticated", "--require-credentials", "--no-config"}));
  EXPECT_EQ(2, both.wait_exit());
}

TEST(CtlAuth, RequireCredentialsClosesLoopbackToo) {
  TempDir dir;
  AuthDaemon d;
  ASSERT_TRUE(d.start(dir, {"--listen", "tcp://127.0.0.1:0", "--no-config", "--require-credentials"})) << d.log();
  RunResult r = run({kCtl, "--device", d.uri(), "effect", "dof", "off"}, dir);
  EXPECT_EQ(4, r.status) << r.err;
  EXPECT_TRUE(has(r.err, "set_config needs role installer")) << r.err;
  EXPECT_TRUE(has(d.log(), "nobody can authenticate")) << d.log();
  EXPECT_EQ(0, d.stop());
}

}  // namespace
}  // namespace depthcue::testing
