// depthcued as a process: start-up, SIGTERM, persistence across restarts, a
// corrupt config file, bad command lines.
#include <gtest/gtest.h>

#include <cstdlib>
#include <mutex>
#include <string>
#include <vector>

#include "depthcue/host/device.h"
#include "process.h"

namespace depthcue::testing {
namespace {

const std::string kDaemon = DEPTHCUED_PATH;

std::unique_ptr<host::Device> connect(const std::string& uri) {
  host::ConnectOptions o;
  o.reconnect = false;
  Status s;
  auto d = host::Device::connect(uri, o, &s);
  EXPECT_TRUE(s.is_ok()) << s.to_string();
  return d;
}

// The environment that LD_PRELOADs the slow initialiser into depthcued. Under
// AddressSanitizer the runtime must be the first library of the process, and the
// preloaded one would come before it: ASan then refuses to start (the asan preset), so
// the check of that order is turned off for this child (the initialiser only sleeps).
std::vector<std::string> slow_start_env(const std::string& mark) {
  std::vector<std::string> env = {std::string("LD_PRELOAD=") + SLOW_START_PRELOAD,
                                  "DEPTHCUE_SLOW_START_MARK=" + mark, "DEPTHCUE_SLOW_START_MS=1000"};
#if defined(__SANITIZE_ADDRESS__)
  const char* asan = std::getenv("ASAN_OPTIONS");
  env.push_back(std::string("ASAN_OPTIONS=") + (asan ? std::string(asan) + ":" : "") + "verify_asan_link_order=0");
#endif
  return env;
}

TEST(Daemon, StopsCleanlyOnSigtermAndSaysGoodbye) {
  TempDir dir;
  Daemon d;
  ASSERT_TRUE(d.start(kDaemon, dir, {"--no-config"})) << d.log();
  // The callback runs on the SDK's callback thread: `reason` is guarded, and declared
  // before the device so that it outlives every callback (ThreadSanitizer found the
  // string written there while this thread destroyed it).
  std::mutex reason_mu;
  std::string reason;
  auto dev = connect(d.uri());
  ASSERT_TRUE(dev);
  dev->set_connection_callback([&](host::ConnectionState s, const std::string& why) {
    std::lock_guard<std::mutex> lock(reason_mu);
    if (s != host::ConnectionState::kConnected) reason = why;
  });
  EXPECT_EQ(0, d.stop()) << d.log();
  EXPECT_TRUE(eventually([&] { return dev->state() == host::ConnectionState::kFailed; }));
  EXPECT_NE(std::string::npos, dev->last_error().find("device shutting down")) << dev->last_error();
  EXPECT_TRUE(eventually([&] {
    std::lock_guard<std::mutex> lock(reason_mu);
    return reason.find("device shutting down") != std::string::npos;
  }));
  const std::string log = d.log();
  EXPECT_NE(std::string::npos, log.find("SIGTERM: stopping")) << log;
  EXPECT_NE(std::string::npos, log.find("stopped")) << log;
}

TEST(Daemon, TheReadyFileIsRemovedAtACleanExit) {
  TempDir dir;
  Daemon d;
  ASSERT_TRUE(d.start(kDaemon, dir, {"--no-config"})) << d.log();
  ASSERT_TRUE(exists(d.ready_file()));
  EXPECT_EQ(0, d.stop()) << d.log();
  EXPECT_FALSE(exists(d.ready_file())) << "a ready file naming a process that is gone";
}

TEST(Daemon, ASigtermWhileItsLibrariesStartStopsItCleanly) {
  // A preloaded library's initialiser holds the start for a while (as a slow
  // library start does) and says when it runs: the signal lands in it.
  TempDir dir;
  const std::string mark = dir.file("in-initialisers");
  ChildProcess p;
  ASSERT_TRUE(p.start({kDaemon, "--source", "test-pattern", "--size", "160x120", "--listen", "tcp://127.0.0.1:0",
                       "--discovery-port", "off", "--no-config", "--backend", "cpu", "--stereo", "none"},
                      dir.file("out"), dir.file("err"),
                      slow_start_env(mark)));
  ASSERT_TRUE(eventually([&] { return exists(mark); }));
  p.signal(SIGTERM);
  EXPECT_EQ(0, p.wait(std::chrono::milliseconds(60000))) << "128 + 15: killed by the signal\n"
                                                         << read_text(dir.file("err"));
}

TEST(Daemon, ASavedConfigurationSurvivesARestart) {
  TempDir dir;
  const std::string cfg = dir.file("cfg");
  Daemon a;
  ASSERT_TRUE(a.start(kDaemon, dir, {"--config-dir", cfg})) << a.log();
  {
    auto dev = connect(a.uri());
    ASSERT_TRUE(dev);
    ASSERT_TRUE(dev->set({"focus.distance_m=2.75", "desat.enabled=off"}).is_ok());
    std::string path;
    ASSERT_TRUE(dev->save(&path).is_ok());
    EXPECT_EQ(cfg + "/config.json", path);
  }
  ASSERT_EQ(0, a.stop());
  Daemon b;
  ASSERT_TRUE(b.start(kDaemon, dir, {"--config-dir", cfg})) << b.log();
  auto dev = connect(b.uri());
  ASSERT_TRUE(dev);
  protocol::DeviceConfig c;
  ASSERT_TRUE(dev->get_config(&c).is_ok());
  EXPECT_FLOAT_EQ(2.75f, c.params.focus_distance_m);
  EXPECT_FALSE(c.params.effects.desaturation);
  EXPECT_EQ(0u, dev->info().config_origin.find("saved")) << dev->info().config_origin;
  dev.reset();
  EXPECT_EQ(0, b.stop());
}

TEST(Daemon, ACorruptConfigFileIsSaidAndSurvived) {
  TempDir dir;
  const std::string cfg = dir.file("cfg");
  ::mkdir(cfg.c_str(), 0755);
  write_text(cfg + "/config.json", "{\"config\": {\"focus\": {\"distance_m\": ");  // cut short
  Daemon d;
  ASSERT_TRUE(d.start(kDaemon, dir, {"--config-dir", cfg})) << d.log();
  auto dev = connect(d.uri());
  ASSERT_TRUE(dev);
  EXPECT_EQ(0u, dev->info().config_origin.find("defaults")) << dev->info().config_origin;
  EXPECT_NE(std::string::npos, dev->info().config_origin.find("unusable")) << dev->info().config_origin;
  dev.reset();
  EXPECT_EQ(0, d.stop());
  EXPECT_NE(std::string::npos, d.log().find("config.json is unusable")) << d.log();
  EXPECT_TRUE(exists(cfg + "/config.json.corrupt"));
}

TEST(Daemon, BadCommandLinesFailWithOneLine) {
  TempDir dir;
  struct Case {
    std::vector<std::string> args;
    int status;
    const char* says;
  } cases[] = {
      {{"--backend", "quantum"}, 2, "backend 'quantum' is not one of cpu, cuda, auto"},
      {{"--listen", "udp://x:1"}, 2, "does not start with tcp://"},
      {{"--size", "big"}, 2, "is not WIDTHxHEIGHT"},
      {{"--source", "nonesuch", "--no-config"}, 1, "source 'nonesuch' is not in this build"},
      {{"--source", "test-pattern", "--size", "4x4", "--no-config"}, 1, "width = 4 is out of range"},
      {{"--discovery-port", "x"}, 2, "is not a port"},
  };
  for (const auto& k : cases) {
    std::vector<std::string> args = {kDaemon};
    args.insert(args.end(), k.args.begin(), k.args.end());
    const RunResult r = run(args, dir);
    EXPECT_EQ(k.status, r.status) << r.err;
    EXPECT_NE(std::string::npos, r.err.find(k.says)) << r.err;
  }
  // A port already taken.
  Daemon d;
  ASSERT_TRUE(d.start(kDaemon, dir, {"--no-config"}));
  const RunResult r = run({kDaemon, "--source", "test-pattern", "--no-config", "--listen", d.uri()}, dir);
  EXPECT_EQ(1, r.status);
  EXPECT_NE(std::string::npos, r.err.find("cannot listen on")) << r.err;
  EXPECT_EQ(0, d.stop());
}

}  // namespace
}  // namespace depthcue::testing
