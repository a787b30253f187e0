// depthcue-ctl end to end against a real depthcued process on loopback: every
// command, human and --json output, one-line reasons and exit codes.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#if defined(DEPTHCUE_WITH_VIDEOIO)
#include <opencv2/videoio.hpp>
#endif

#include "depthcue/protocol/adapter.h"
#include "process.h"

namespace depthcue::testing {
namespace {

using nlohmann::json;

const std::string kCtl = DEPTHCUE_CTL_PATH;
const std::string kDaemon = DEPTHCUED_PATH;

// A default value as `get` prints it (the defaults are depthcue::Params').
std::string default_text(const std::string& path) {
  std::string t;
  EXPECT_TRUE(protocol::get_value_text(protocol::DeviceConfig{}, path, &t).is_ok());
  return t;
}

int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

class Ctl : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(daemon_.start(kDaemon, dir_, {"--config-dir", dir_.file("cfg")})) << daemon_.log();
  }
  void TearDown() override { EXPECT_EQ(0, daemon_.stop()); }

  RunResult ctl(std::vector<std::string> args) {
    std::vector<std::string> a = {kCtl, "--device", daemon_.uri()};
    a.insert(a.end(), args.begin(), args.end());
    return run(a, dir_);
  }
  // A failure: the exit status, one line on stderr naming the command.
  void expect_failure(const RunResult& r, int status, const std::string& says) {
    EXPECT_EQ(status, r.status) << r.err;
    EXPECT_EQ(1, lines(r.err)) << r.err;
    EXPECT_EQ(0u, r.err.find("depthcue-ctl: ")) << r.err;
    EXPECT_NE(std::string::npos, r.err.find(says)) << r.err;
  }
  json parse(const std::string& s) {
    try {
      return json::parse(s);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not JSON: " << s << ": " << e.what();
      return json();
    }
  }

  TempDir dir_;
  Daemon daemon_;
};

TEST_F(Ctl, InfoHumanAndJson) {
  RunResult r = ctl({"info"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.out.find("model:        depthcue-sim")) << r.out;
  EXPECT_NE(std::string::npos, r.out.find("(test source)")) << r.out;
  r = ctl({"info", "--json"});
  ASSERT_EQ(0, r.status) << r.err;
  const json j = parse(r.out);
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_EQ("depthcue-sim", j["info"]["identity"]["model"]);
  EXPECT_EQ(160, j["info"]["width_px"]);
}

TEST_F(Ctl, GetSetFocusEffect) {
  RunResult r = ctl({"get", "focus.distance_m"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_EQ(default_text("focus.distance_m") + "\n", r.out);
  r = ctl({"get", "dof"});
  ASSERT_EQ(0, r.status);
  EXPECT_NE(std::string::npos, r.out.find("dof.aperture_mm = " + default_text("dof.aperture_mm"))) << r.out;
  EXPECT_EQ(std::string::npos, r.out.find("focus.")) << r.out;
  r = ctl({"set", "focus.distance_m=3", "dof.aperture_mm=8"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.out.find("focus.distance_m = 3, dof.aperture_mm = 8")) << r.out;
  r = ctl({"--json", "set", "contrast.gamma=1.5,1.5"});
  ASSERT_EQ(0, r.status) << r.err;
  json j = parse(r.out);
  EXPECT_EQ(json::array({"contrast.gamma"}), j["changed"]);
  const std::uint64_t gen = j["generation"].get<std::uint64_t>();
  r = ctl({"focus", "4.5", "--json"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_EQ(gen + 1, parse(r.out)["generation"].get<std::uint64_t>());
  r = ctl({"effect", "desat", "off"});
  ASSERT_EQ(0, r.status) << r.err;
  r = ctl({"get", "desat.enabled", "--json"});
  ASSERT_EQ(0, r.status);
  j = parse(r.out);
  EXPECT_EQ(false, j["value"].get<bool>());
  r = ctl({"get", "--json"});
  ASSERT_EQ(0, r.status);
  j = parse(r.out);
  EXPECT_FLOAT_EQ(4.5f, j["config"]["focus"]["distance_m"].get<float>());
  EXPECT_EQ(gen + 2, j["generation"].get<std::uint64_t>());
}

TEST_F(Ctl, RefusalsAreOneLineWithTheFieldAndExit4) {
  expect_failure(ctl({"set", "decomposition.levels=99"}), 4, "decomposition.levels = 99 is out of range [1, 8]");
  expect_failure(ctl({"set", "decomposition.levels=0"}), 4, "decomposition.levels");
  expect_failure(ctl({"focus", "nan"}), 4, "focus.distance_m = nan");
  expect_failure(ctl({"set", "dof.aperture_mm=-1"}), 4, "dof.aperture_mm");
  expect_failure(ctl({"effect", "sparkle", "on"}), 4, "'sparkle.enabled' is not a configuration field");
  RunResult r = ctl({"--json", "set", "desat.xi=0"});
  expect_failure(r, 4, "desat.xi");
  const json j = parse(r.out);
  EXPECT_FALSE(j["ok"].get<bool>());
  EXPECT_EQ("invalid_argument", j["error"]["code"]);
  EXPECT_EQ(4, j["error"]["exit"]);
  // Nothing of it was applied.
  r = ctl({"get", "desat.xi"});
  EXPECT_EQ(default_text("desat.xi") + "\n", r.out);
}

TEST_F(Ctl, RefinementAndTemporalFilterByDottedPath) {
  EXPECT_EQ("fill_median\n", ctl({"get", "refinement.mode"}).out);
  EXPECT_EQ("on\n", ctl({"get", "temporal.enabled"}).out);
  RunResult r = ctl({"get", "temporal"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.out.find("temporal.a_max = " + default_text("temporal.a_max"))) << r.out;
  r = ctl({"set", "refinement.mode=paper", "temporal.enabled=off", "refinement.fill_median.radius_px=4",
           "temporal.confirm_frames=2"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.out.find("refinement.mode = paper")) << r.out;
  EXPECT_NE(std::string::npos, r.out.find("temporal.enabled = off")) << r.out;
  EXPECT_EQ("paper\n", ctl({"get", "refinement.mode"}).out);
  EXPECT_EQ("4\n", ctl({"get", "refinement.fill_median.radius_px"}).out);
  EXPECT_EQ("off\n", ctl({"get", "temporal.enabled"}).out);
  const json j = parse(ctl({"get", "--json"}).out);
  EXPECT_EQ("REFINEMENT_MODE_PAPER", j["config"]["refinement"]["mode"]);
  EXPECT_EQ(2, j["config"]["temporal"]["confirm_frames"].get<int>());
  // Out of range: exit 4 naming the field, nothing applied.
  expect_failure(ctl({"set", "refinement.fill_median.radius_px=9"}), 4,
                 "refinement.fill_median.radius_px = 9 is out of range [1, 8]");
  expect_failure(ctl({"set", "temporal.a_max=1"}), 4, "temporal.a_max = 1 is out of range [0, 0.99]");
  expect_failure(ctl({"set", "temporal.enabled=on", "temporal.tau_disparity_px2=0"}), 4,
                 "temporal.tau_disparity_px2 = 0 is out of range (0, 1e6]");
  EXPECT_EQ("off\n", ctl({"get", "temporal.enabled"}).out);
  // Not values: exit 2.
  expect_failure(ctl({"set", "refinement.mode=median"}), 2, "is not one of paper, fill_median");
  expect_failure(ctl({"set", "temporal.max_hold_frames=-1"}), 2, "is not a non-negative integer");
  // Saved and back after a reset and a restart of nothing but the settings.
  ASSERT_EQ(0, ctl({"save"}).status);
  EXPECT_NE(std::string::npos, read_text(dir_.file("cfg/config.json")).find("\"REFINEMENT_MODE_PAPER\""));
  ASSERT_EQ(0, ctl({"reset"}).status);
  EXPECT_EQ("fill_median\n", ctl({"get", "refinement.mode"}).out);
  EXPECT_EQ("on\n", ctl({"get", "temporal.enabled"}).out);
}

TEST_F(Ctl, BadCommandLinesExit2) {
  expect_failure(ctl({"set", "focus.distance_m=far"}), 2, "is not a number");
  expect_failure(ctl({"set", "focus=3"}), 2, "is a group");
  expect_failure(ctl({"effect", "dof", "maybe"}), 2, "not on or off");
  expect_failure(ctl({"focus", "close"}), 2, "is not a number");
  expect_failure(ctl({"get", "nope.nothing"}), 2, "not a configuration field");
  expect_failure(ctl({"snapshot", dir_.file("x.pfm")}), 2, "use --stream disparity");
  expect_failure(ctl({"snapshot", dir_.file("x.gif")}), 2, "unknown extension");
  expect_failure(ctl({"snapshot", dir_.file("x.ppm"), "--stream", "depth"}), 2, "is not one of enhanced");
  RunResult r = ctl({"--json", "frobnicate"});
  EXPECT_EQ(2, r.status);
  r = run({kCtl}, dir_);
  EXPECT_NE(0, r.status);
}

TEST_F(Ctl, FocusNearestWithARoiAndFocusShow) {
  RunResult r = ctl({"focus", "show"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.out.find("mode:      distance (5 m)")) << r.out;
  r = ctl({"focus", "nearest", "--roi", "0.1,0.4,0.8,0.6"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.out.find("focus.mode = nearest")) << r.out;
  EXPECT_NE(std::string::npos, r.out.find("focus.roi.x = 0.1")) << r.out;
  EXPECT_EQ("0.6\n", ctl({"get", "focus.roi.h"}).out);
  r = ctl({"focus", "show"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.out.find("mode:      nearest")) << r.out;
  EXPECT_NE(std::string::npos, r.out.find("roi:       x 0.1, y 0.4, w 0.8, h 0.6")) << r.out;
  EXPECT_NE(std::string::npos, r.out.find("focus:     ")) << r.out;
  // Without --roi the ROI stays; the JSON has the settings and where it focused and why.
  ASSERT_EQ(0, ctl({"focus", "nearest"}).status);
  const json j = parse(ctl({"--json", "focus", "show"}).out);
  EXPECT_EQ("nearest", j["mode"]);
  EXPECT_FLOAT_EQ(0.8f, j["settings"]["roi"]["w"].get<float>());
  EXPECT_TRUE(j.contains("focus"));
  // And back to a distance.
  ASSERT_EQ(0, ctl({"focus", "3"}).status);
  EXPECT_EQ("distance\n", ctl({"get", "focus.mode"}).out);
}

TEST_F(Ctl, ABadRoiIsRefusedNamingTheField) {
  expect_failure(ctl({"focus", "nearest", "--roi", "0.25,0.5,0,0.5"}), 4, "focus.roi.w = 0 is out of range (0, 1]");
  expect_failure(ctl({"focus", "nearest", "--roi", "-0.1,0.5,0.5,0.5"}), 4, "focus.roi.x = -0.1 is out of range [0, 1]");
  expect_failure(ctl({"focus", "nearest", "--roi", "0.6,0.5,0.5,0.5"}), 4, "x + w must not exceed 1");
  expect_failure(ctl({"focus", "nearest", "--roi", "nan,0.5,0.5,0.5"}), 4, "focus.roi.x = nan");
  expect_failure(ctl({"set", "focus.roi.h=1.5"}), 4, "focus.roi.h = 1.5 is out of range (0, 1]");
  // Text that is not four numbers is a bad command line.
  expect_failure(ctl({"focus", "nearest", "--roi", "0.1,0.2"}), 2, "is not x,y,w,h");
  expect_failure(ctl({"focus", "nearest", "--roi", "a,b,c,d"}), 2, "is not x,y,w,h");
  expect_failure(ctl({"focus", "3", "--roi", "0,0,1,1"}), 2, "--roi goes with focus nearest");
  // Nothing was applied.
  EXPECT_EQ("distance\n", ctl({"get", "focus.mode"}).out);
}

TEST_F(Ctl, ConditionalSet) {
  RunResult r = ctl({"--json", "get"});
  const std::uint64_t gen = parse(r.out)["generation"].get<std::uint64_t>();
  ASSERT_EQ(0, ctl({"set", "focus.distance_m=7"}).status);
  expect_failure(ctl({"set", "--if-generation", std::to_string(gen), "focus.distance_m=1"}), 4,
                 "generation is " + std::to_string(gen + 1));
  EXPECT_EQ(0, ctl({"set", "--if-generation", std::to_string(gen + 1), "focus.distance_m=1"}).status);
}

TEST_F(Ctl, SaveResetAndPersistence) {
  ASSERT_EQ(0, ctl({"set", "focus.distance_m=2.5"}).status);
  RunResult r = ctl({"save", "--json"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_EQ(dir_.file("cfg") + "/config.json", parse(r.out)["path"]);
  EXPECT_NE(std::string::npos, read_text(dir_.file("cfg/config.json")).find("\"distance_m\": 2.5"));
  r = ctl({"reset"});
  ASSERT_EQ(0, r.status);
  EXPECT_NE(std::string::npos, r.out.find("not saved"));
  EXPECT_EQ(default_text("focus.distance_m") + "\n", ctl({"get", "focus.distance_m"}).out);
}

TEST_F(Ctl, StatsOnceAndWatch) {
  RunResult r = ctl({"stats"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.out.find("processed")) << r.out;
  EXPECT_NE(std::string::npos, r.out.find("stage")) << r.out;
  // The backend is named once the processor is made (on the daemon's init thread,
  // after the first plain pictures): wait for it, then watch.
  EXPECT_TRUE(eventually(
      [&] {
        const RunResult s = ctl({"stats", "--json"});
        return s.status == 0 && parse(s.out)["statistics"].value("backend", "") == "cpu";
      },
      std::chrono::milliseconds(20000)))
      << ctl({"stats"}).out;
  r = ctl({"stats", "--watch", "--count", "3", "--interval-ms", "100", "--json"});
  ASSERT_EQ(0, r.status) << r.err;
  ASSERT_EQ(3, lines(r.out)) << r.out;
  const json last = parse(r.out.substr(r.out.rfind('\n', r.out.size() - 2) + 1));
  EXPECT_TRUE(last["statistics"].contains("frames_captured"));
  EXPECT_EQ("cpu", last["statistics"]["backend"]);
}

TEST_F(Ctl, SnapshotsByExtension) {
  RunResult r = ctl({"snapshot", dir_.file("a.ppm")});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_EQ("P6\n160 120", read_text(dir_.file("a.ppm")).substr(0, 10));
  r = ctl({"snapshot", dir_.file("d.pfm"), "--stream", "disparity", "--json"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_EQ("Pf", read_text(dir_.file("d.pfm")).substr(0, 2));
  EXPECT_EQ("STREAM_KIND_DISPARITY", parse(r.out)["frame"]["stream"]);
  r = ctl({"snapshot", dir_.file("raw.jpg"), "--stream", "raw"});
  ASSERT_EQ(0, r.status) << r.err;
  const std::string jpg = read_text(dir_.file("raw.jpg"));
  ASSERT_GT(jpg.size(), 2u);
  EXPECT_EQ('\xFF', jpg[0]);
  EXPECT_EQ('\xD8', jpg[1]);
  expect_failure(ctl({"snapshot", "/nonexistent-dir/a.ppm"}), 5, "/nonexistent-dir/a.ppm");
}

TEST_F(Ctl, RecordFrames) {
  RunResult r = ctl({"record", dir_.file("rec"), "--frames", "3", "--codec", "raw", "--json"});
  ASSERT_EQ(0, r.status) << r.err;
  const json j = parse(r.out);
  EXPECT_EQ(3, j["frames"]);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(exists(dir_.file("rec/frame_00000" + std::to_string(i) + ".ppm")));
  const std::string index = read_text(dir_.file("rec/frames.jsonl"));
  ASSERT_EQ(3, lines(index)) << index;
  EXPECT_EQ("frame_000000.ppm", json::parse(index.substr(0, index.find('\n')))["file"]);
  expect_failure(ctl({"record", dir_.file("rec2"), "--frames", "0"}), 2, "--frames");
}

#if defined(DEPTHCUE_WITH_VIDEOIO)
// record --codec h264 writes one Annex-B file that FFmpeg (through OpenCV's
// VideoCapture: its own demuxer and decoder, not the SDK's) plays to the end.
TEST_F(Ctl, RecordH264WritesAStreamFfmpegDecodes) {
  const int n = 12;
  RunResult r = ctl({"record", dir_.file("h264"), "--frames", std::to_string(n), "--codec", "h264",
                     "--h264-bitrate-kbps", "4000", "--h264-refresh-frames", "5", "--json"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_EQ(n, parse(r.out)["frames"]);
  const std::string path = dir_.file("h264/stream.h264");
  ASSERT_TRUE(exists(path));
  EXPECT_FALSE(exists(path + ".part"));
  const std::string bytes = read_text(path);
  ASSERT_GT(bytes.size(), 4u);
  EXPECT_EQ(std::string("\0\0\0\1", 4), bytes.substr(0, 4)) << "Annex-B: a start code first";
  const std::string index = read_text(dir_.file("h264/frames.jsonl"));
  ASSERT_EQ(n, lines(index)) << index;
  const json first = json::parse(index.substr(0, index.find('\n')));
  EXPECT_EQ("stream.h264", first["file"]);
  EXPECT_EQ(0, first["offset"]);
  EXPECT_EQ(true, first["keyframe"]);
  EXPECT_EQ("CODEC_H264", first["codec"]);

  cv::VideoCapture cap(path, cv::CAP_FFMPEG);
  ASSERT_TRUE(cap.isOpened()) << path;
  cv::Mat picture;
  int decoded = 0;
  while (cap.read(picture)) {
    EXPECT_EQ(CV_8UC3, picture.type());
    EXPECT_GT(picture.cols, 0);
    ++decoded;
  }
  EXPECT_EQ(n, decoded);
  expect_failure(ctl({"record", dir_.file("h264b"), "--frames", "2", "--codec", "h264", "--h264-bitrate-kbps", "5"}),
                 4, "subscribe.h264_bitrate_kbps");
}
#endif

TEST_F(Ctl, DiscoverOnLoopback) {
  const std::string at = "127.0.0.1:" + std::to_string(daemon_.discovery_port());
  RunResult r = ctl({"discover", "--address", at, "--wait-ms", "500"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.out.find(daemon_.uri())) << r.out;
  r = ctl({"discover", "--address", at, "--wait-ms", "500", "--json"});
  ASSERT_EQ(0, r.status);
  const json j = parse(r.out);
  ASSERT_EQ(1u, j["devices"].size());
  EXPECT_EQ(daemon_.uri(), j["devices"][0]["control_uri"]);
  EXPECT_EQ("depthcue-sim", j["devices"][0]["model"]);
}

// A rectified calibration of the daemon's 160x120 test pattern (Middlebury calib.txt).
const char* kCalib160 =
    "cam0=[200 0 80; 0 200 60; 0 0 1]\ncam1=[200 0 84; 0 200 60; 0 0 1]\ndoffs=4\nbaseline=120\n"
    "width=160\nheight=120\n";
// The raw pair of the same camera (KITTI calib_cam_to_cam.txt), which the device rectifies.
const char* kKitti160 =
    "S_02: 160 120\nK_02: 200 0 80 0 200 60 0 0 1\nD_02: -0.01 0.001 0 0 0\nR_02: 1 0 0 0 1 0 0 0 1\n"
    "T_02: 0.06 0 0\nS_03: 160 120\nK_03: 201 0 81 0 201 61 0 0 1\nD_03: -0.01 0.001 0 0 0\n"
    "R_03: 1 0 0 0 1 0 0 0 1\nT_03: -0.47 0 0\n";

TEST_F(Ctl, CalibrationShowLoadClear) {
  RunResult r = ctl({"calibration", "show"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.out.find("none installed")) << r.out;
  r = ctl({"calibration", "show", "--json"});
  ASSERT_EQ(0, r.status) << r.err;
  json j = parse(r.out);
  EXPECT_FALSE(j["installed"].get<bool>());
  EXPECT_TRUE(j["calibration"].is_null());

  write_text(dir_.file("calib.txt"), kCalib160);
  r = ctl({"calibration", "load", dir_.file("calib.txt")});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.out.find("installed: 160x120, rectified")) << r.out;
  EXPECT_NE(std::string::npos, r.out.find("saved to " + dir_.file("cfg") + "/config.json")) << r.out;
  // Saved: the device's config.json holds it.
  EXPECT_NE(std::string::npos, read_text(dir_.file("cfg/config.json")).find("\"calibration\""));
  r = ctl({"calibration", "show"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.out.find("calibration:  " + dir_.file("calib.txt"))) << r.out;
  EXPECT_NE(std::string::npos, r.out.find("image size:   160x120 px")) << r.out;
  EXPECT_NE(std::string::npos, r.out.find("baseline 0.12 m")) << r.out;
  EXPECT_NE(std::string::npos, r.out.find("rectified (")) << r.out;
  EXPECT_EQ("200\n", ctl({"get", "calibration.left.fx"}).out);

  write_text(dir_.file("calib_cam_to_cam.txt"), kKitti160);
  r = ctl({"--json", "calibration", "load", dir_.file("calib_cam_to_cam.txt"), "--no-save"});
  ASSERT_EQ(0, r.status) << r.err;
  j = parse(r.out);
  EXPECT_EQ("kitti", j["format"]);
  EXPECT_FALSE(j["rectified"].get<bool>());
  EXPECT_FALSE(j["saved"].get<bool>());
  const std::uint64_t gen = j["generation"].get<std::uint64_t>();
  r = ctl({"calibration", "show", "--json"});
  j = parse(r.out);
  EXPECT_TRUE(j["installed"].get<bool>());
  EXPECT_EQ(gen, j["generation"].get<std::uint64_t>());
  EXPECT_FALSE(j["calibration"]["rectified"].get<bool>());
  EXPECT_EQ(5u, j["calibration"]["left"]["distortion"].size());
  // --no-save left the saved (rectified) one on disk.
  EXPECT_NE(std::string::npos, read_text(dir_.file("cfg/config.json")).find("\"rectified\": true"));

  r = ctl({"calibration", "clear"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.out.find("calibration cleared")) << r.out;
  EXPECT_NE(std::string::npos, ctl({"calibration", "show"}).out.find("none installed"));
  EXPECT_EQ(std::string::npos, read_text(dir_.file("cfg/config.json")).find("\"calibration\""));
  EXPECT_EQ("none\n", ctl({"get", "calibration"}).out);
}

TEST_F(Ctl, CalibrationRefusalsNameTheFieldOrTheFile) {
  std::string big = kCalib160;
  big.replace(big.find("width=160"), 9, "width=640");
  write_text(dir_.file("big.txt"), big);
  expect_failure(ctl({"calibration", "load", dir_.file("big.txt")}), 4,
                 "calibration.width = 640 is not the camera's width");
  RunResult r = ctl({"--json", "calibration", "load", dir_.file("big.txt")});
  EXPECT_EQ(4, parse(r.out)["error"]["exit"]);
  EXPECT_EQ("invalid_argument", parse(r.out)["error"]["code"]);
  std::string flipped = kKitti160;
  flipped.replace(flipped.find("R_03: 1 0 0 0 1 0 0 0 1"), 23, "R_03: -1 0 0 0 1 0 0 0 -1");
  write_text(dir_.file("flipped.txt"), flipped);
  expect_failure(ctl({"calibration", "load", dir_.file("flipped.txt")}), 4, "calibration.rotation");
  std::string no_t = kKitti160;
  no_t.erase(no_t.find("T_03"));
  write_text(dir_.file("no_t.txt"), no_t);
  expect_failure(ctl({"calibration", "load", dir_.file("no_t.txt")}), 5, dir_.file("no_t.txt") + ": missing key T_03");
  write_text(dir_.file("junk.txt"), "hello\n");
  expect_failure(ctl({"calibration", "load", dir_.file("junk.txt")}), 5, "not a calibration file");
  expect_failure(ctl({"calibration", "load", dir_.file("absent.yml")}), 5, dir_.file("absent.yml"));
  expect_failure(ctl({"set", "calibration.width=160"}), 2, "calibration load");
  expect_failure(ctl({"calibration"}), 2, "");
  // Nothing was installed.
  EXPECT_NE(std::string::npos, ctl({"calibration", "show"}).out.find("none installed"));
}

TEST_F(Ctl, ASavedCalibrationIsThereAfterTheDaemonRestarts) {
  write_text(dir_.file("calib.txt"), kCalib160);
  ASSERT_EQ(0, ctl({"calibration", "load", dir_.file("calib.txt")}).status);
  ASSERT_EQ(0, ctl({"reset"}).status);  // a reset keeps it
  EXPECT_EQ(0, daemon_.stop());
  ASSERT_TRUE(daemon_.start(kDaemon, dir_, {"--config-dir", dir_.file("cfg")})) << daemon_.log();
  RunResult r = ctl({"calibration", "show", "--json"});
  ASSERT_EQ(0, r.status) << r.err;
  const json j = parse(r.out);
  ASSERT_TRUE(j["installed"].get<bool>()) << r.out;
  EXPECT_EQ(dir_.file("calib.txt"), j["calibration"]["source"]);
  EXPECT_EQ(160, j["calibration"]["width"]);
}

TEST_F(Ctl, StatsShowThePipelineFields) {
  RunResult r = ctl({"stats"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.out.find("pipeline: enhanced ")) << r.out;
  EXPECT_NE(std::string::npos, r.out.find("exposure to sent p50")) << r.out;
  r = ctl({"stats", "--json"});
  ASSERT_EQ(0, r.status) << r.err;
  const json st = parse(r.out)["statistics"];
  for (const char* key : {"frames_plain", "frames_deadline_missed", "gpu_faults", "gpu_recoveries", "exposure_to_sent_p50_ms",
                          "exposure_to_sent_p99_ms", "matcher", "disparity_bad2_percent", "rectifying",
                          "enhanced_ready", "disparity_source", "stages"})
    EXPECT_TRUE(st.contains(key)) << key << " in " << r.out;
  EXPECT_EQ(0u, st["disparity_source"].get<std::string>().find("DISPARITY_SOURCE_")) << r.out;
}

// A still camera is a frozen picture: `watch` prints the SDK's frozen event as it
// comes (one JSON object per event), then the summary with its count.
TEST_F(Ctl, WatchPrintsTheFrozenPictureOfAStillCamera) {
  Daemon still;
  ASSERT_TRUE(still.start(kDaemon, dir_, {"--still", "--no-config"})) << still.log();
  RunResult r = run({kCtl, "--device", still.uri(), "--json", "watch", "--duration-s", "5", "--frozen-ms", "300",
                     "--late-ms", "0", "--stalled-ms", "0"},
                    dir_);
  EXPECT_EQ(0, still.stop());
  ASSERT_EQ(0, r.status) << r.err;
  json frozen, summary;
  std::size_t at = 0;
  while (at < r.out.size()) {
    const std::size_t nl = r.out.find('\n', at);
    const json j = parse(r.out.substr(at, nl - at));
    at = nl == std::string::npos ? r.out.size() : nl + 1;
    if (j.value("event", "") == "frozen" && j.value("raised", false)) frozen = j;
    if (j.contains("ok")) summary = j;
  }
  ASSERT_FALSE(frozen.is_null()) << r.out;
  EXPECT_EQ("enhanced", frozen["stream"]);
  EXPECT_GE(frozen["duration_ms"].get<double>(), 300.0);
  EXPECT_NE(std::string::npos, frozen["description"].get<std::string>().find("frozen: stream enhanced")) << r.out;
  ASSERT_FALSE(summary.is_null()) << r.out;
  EXPECT_TRUE(summary["ok"].get<bool>());
  EXPECT_GT(summary["frames"].get<int>(), 3);
  EXPECT_EQ(1, summary["events"]["frozen"].get<int>()) << r.out;
  // A bad limit is a bad command line.
  expect_failure(ctl({"watch", "--frozen-frames", "1"}), 2, "picture_watch.frozen_frames = 1");
}

TEST(CtlUnreachable, ExitsWith3AndOneLine) {
  TempDir dir;
  std::uint16_t port;
  {
    Status s;
    auto l = protocol::TcpListener::listen({"127.0.0.1", 0}, &s);
    port = l->local_endpoint().port;
  }
  const RunResult r = run({kCtl, "--device", "tcp://127.0.0.1:" + std::to_string(port), "--json", "info"}, dir);
  EXPECT_EQ(3, r.status);
  EXPECT_EQ(1, lines(r.err)) << r.err;
  EXPECT_NE(std::string::npos, r.err.find("Connection refused")) << r.err;
  EXPECT_FALSE(json::parse(r.out)["ok"].get<bool>());
}

}  // namespace
}  // namespace depthcue::testing
