// depthcue-camera-bench: its bookkeeping on hand-made frame headers (gaps,
// window, percentiles), and the real executable against a depthcued process on
// loopback (a report with frames and no loss; the exit status and report for a
// bad address and for a device that is not there).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "camera_report.h"
#include "process.h"

namespace depthcue::testing {
namespace {

using camera_bench::SequenceGaps;
using camera_bench::StreamTally;
using nlohmann::json;

const std::string kBench = DEPTHCUE_CAMERA_BENCH_PATH;
const std::string kDaemon = DEPTHCUED_PATH;

protocol::FrameMeta meta(std::uint64_t capture_seq, std::uint64_t output_seq, std::int64_t capture_ns,
                      std::uint32_t stereo_us) {
  protocol::FrameMeta m;
  m.capture_sequence = capture_seq;
  m.output_sequence = output_seq;
  m.capture_time_unix_ns = capture_ns;
  m.send_time_unix_ns = capture_ns + 1'000'000;
  m.width_px = 64;
  m.height_px = 48;
  m.codec = protocol::Codec::kJpeg;
  m.stages = {{"capture", 100}, {"stereo", stereo_us}};
  return m;
}

TEST(CameraReport, PercentileIsTheNearestRank) {
  std::vector<double> v;
  for (int i = 100; i >= 1; --i) v.push_back(i);
  EXPECT_EQ(50, camera_bench::percentile(v, 0.5));
  EXPECT_EQ(99, camera_bench::percentile(v, 0.99));
  EXPECT_EQ(100, camera_bench::percentile(v, 1.0));
  EXPECT_EQ(1, camera_bench::percentile(v, 0.0));
  EXPECT_EQ(7, camera_bench::percentile({7}, 0.99));
  EXPECT_EQ(0, camera_bench::percentile({}, 0.5));
}

TEST(CameraReport, SequenceGapsCountJumpsAndRepeats) {
  SequenceGaps g;
  for (std::uint64_t s : {5, 6, 9, 10, 10, 14, 3}) g.add(s);
  EXPECT_EQ(5u, g.first);
  EXPECT_EQ(14u, g.last);
  EXPECT_EQ(2u, g.gaps);          // 6 -> 9, 10 -> 14
  EXPECT_EQ(5u, g.missing);       // 7, 8, 11, 12, 13
  EXPECT_EQ(2u, g.out_of_order);  // 10 again, 3
}

TEST(CameraReport, TallyMeasuresOnlyTheWindowAndCountsEveryFrame) {
  StreamTally t;
  const std::int64_t base = 1'000'000'000'000;
  // Ten frames 100 ms apart, each received 5 ms (frame 7: 50 ms) after capture;
  // output 4 lost, captures 2 and 3 dropped before processing.
  const std::vector<std::uint64_t> capture = {0, 1, 4, 5, 6, 7, 8, 9, 10, 11};
  std::uint64_t out = 0;
  for (int i = 0; i < 10; ++i) {
    if (i == 4) ++out;
    const std::int64_t cap = base + i * 100'000'000LL;
    const std::int64_t lat = i == 7 ? 50'000'000 : 5'000'000;
    t.add(meta(capture[i], out++, cap, 1000 * (i + 1)), cap + lat, 1000 + i);
  }
  EXPECT_EQ(10u, t.frames());
  ASSERT_TRUE(t.first_receive_ns().has_value());
  EXPECT_EQ(base + 5'000'000, *t.first_receive_ns());
  // The window: frames 2..8 (received at 205 ms .. 805 ms).
  const json j = json::parse(t.to_json(base + 200'000'000, base + 900'000'000, 3).dump());
  EXPECT_EQ(10, j["frames_received"]);
  EXPECT_EQ(1, j["frames_lost"]);
  EXPECT_EQ(1, j["output_sequence"]["gaps"]);
  EXPECT_EQ(2, j["capture_sequence"]["missing"]);
  EXPECT_EQ(3, j["dropped_on_host"]);
  EXPECT_EQ(10, j["config_generations"]["0"]);
  const json& w = j["window"];
  EXPECT_EQ(7, w["frames"]);
  EXPECT_NEAR(10.0, w["fps"].get<double>(), 1e-9);
  EXPECT_NEAR(5.0, w["latency_ms"]["p50"].get<double>(), 1e-9);
  EXPECT_NEAR(50.0, w["latency_ms"]["max"].get<double>(), 1e-9);
  EXPECT_NEAR(50.0, w["latency_ms"]["p99"].get<double>(), 1e-9);
  EXPECT_NEAR(1.0, w["device_ms"]["p50"].get<double>(), 1e-9);
  EXPECT_NEAR(4.0, w["transport_ms"]["p50"].get<double>(), 1e-9);
  EXPECT_NEAR(6.0, w["stages_ms"]["stereo"]["p50"].get<double>(), 1e-9);  // frames 2..8: 3..9 ms
  EXPECT_NEAR(9.0, w["stages_ms"]["stereo"]["max"].get<double>(), 1e-9);
  EXPECT_NEAR(0.1, w["stages_ms"]["capture"]["p99"].get<double>(), 1e-9);
  EXPECT_EQ(1008, w["payload_bytes"]["max"]);
}

class CameraBench : public ::testing::Test {
 protected:
  json report(const std::string& file) {
    try {
      return json::parse(read_text(file));
    } catch (const std::exception& e) {
      ADD_FAILURE() << file << " is not JSON: " << e.what();
      return json();
    }
  }
  TempDir dir_;
};

TEST_F(CameraBench, MeasuresARunningDaemon) {
  Daemon d;
  ASSERT_TRUE(d.start(kDaemon, dir_, {"--no-config"})) << d.log();
  const std::string out = dir_.file("report.json");
  // The limit only guards against a hang: a sanitizer build on a busy machine took
  // over the default 30 s to start, connect and run its 1.7 s.
  const RunResult r = run({kBench, "--device", d.uri(), "--seconds", "1.5", "--warmup-s", "0.2", "--raw-left",
                           "--t0-unix-ns", "1", "--json", out},
                          dir_, std::chrono::milliseconds(180000));
  EXPECT_EQ(0, d.stop());
  ASSERT_EQ(0, r.status) << r.err;
  const json j = report(out);
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_EQ("--t0-unix-ns", j["t0_from"]);
  for (const char* s : {"enhanced", "raw_left"}) {
    const json& st = j["streams"][s];
    EXPECT_EQ(160, st["width"]) << s;
    EXPECT_EQ("jpeg", st["codec"]) << s;
    EXPECT_GE(st["window"]["frames"].get<int>(), 5) << s;  // 20 fps for 1.5 s
    EXPECT_GT(st["window"]["fps"].get<double>(), 0) << s;
    // A frame may be lost only where someone said so: the device's drops for this
    // subscription (a client slower than the stream; an ASan build on a busy machine
    // is one) or the SDK's drops on the host. A loss without either is a defect.
    EXPECT_LE(st["frames_lost"].get<std::uint64_t>(),
              st["subscription_dropped_frames"].get<std::uint64_t>() + st["dropped_on_host"].get<std::uint64_t>())
        << s << ": " << st.dump();
    EXPECT_GT(st["window"]["latency_ms"]["p50"].get<double>(), 0) << s;
    EXPECT_GT(st["window"]["payload_bytes"]["p50"].get<double>(), 0) << s;
  }
  EXPECT_TRUE(j["streams"]["enhanced"]["window"]["stages_ms"].contains("capture"));
  EXPECT_FALSE(j["first_frame_after_t0_ms"].is_null());
  // The device's statistics, as depthcue-ctl stats --json shows them.
  EXPECT_GT(std::stoull(j["statistics"]["frames_processed"].get<std::string>()), 0u);
  EXPECT_EQ("depthcue-sim", j["device"]["identity"]["model"]);
}

TEST_F(CameraBench, BadAddressIsACommandLineError) {
  const std::string out = dir_.file("bad.json");
  const RunResult r = run({kBench, "--device", "carrier-pigeon://x", "--json", out}, dir_);
  EXPECT_EQ(2, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.err.find("--device")) << r.err;
  EXPECT_FALSE(report(out)["ok"].get<bool>());
}

TEST_F(CameraBench, NoDeviceWithinTheConnectTimeoutExits3) {
  const RunResult port = run({kBench, "--pick-port"}, dir_);
  ASSERT_EQ(0, port.status) << port.err;
  const std::string uri = "tcp://127.0.0.1:" + std::to_string(std::stoi(port.out));
  const std::string out = dir_.file("none.json");
  const RunResult r = run({kBench, "--device", uri, "--connect-timeout-s", "0.5", "--json", out}, dir_);
  EXPECT_EQ(3, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.err.find(uri)) << r.err;
  const json j = report(out);
  EXPECT_FALSE(j["ok"].get<bool>());
  EXPECT_GE(j["connect"]["attempts"].get<int>(), 2);
  EXPECT_FALSE(j["connect"]["connected"].get<bool>());
}

}  // namespace
}  // namespace depthcue::testing
