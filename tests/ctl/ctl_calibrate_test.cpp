// depthcue-ctl calibrate and calibration rollback end to end: a real depthcued
// whose synthetic unrectified rig shows a chessboard (--calibration-board), the
// views taken as snapshots of its raw pair, the result installed over the
// source's own calibration and rolled back (docs/FIELD.md).
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "process.h"

namespace depthcue::testing {
namespace {

using nlohmann::json;

const std::string kCtl = DEPTHCUE_CTL_PATH;
const std::string kDaemon = DEPTHCUED_PATH;

class CtlCalibrate : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(daemon_.start(kDaemon, dir_, {"--stereo", "none", "--config-dir", dir_.file("cfg")},
                              {"--source", "synthetic", "--unrectified", "--calibration-board", "--size", "640x360",
                               "--fps", "30"}))
        << daemon_.log();
  }
  void TearDown() override { EXPECT_EQ(0, daemon_.stop()); }

  // A calibration takes as many snapshots as it needs views: the limit is only a
  // hang guard (a loaded machine processes a few frames a second).
  RunResult ctl(std::vector<std::string> args, std::chrono::milliseconds limit = std::chrono::milliseconds(240000)) {
    std::vector<std::string> a = {kCtl, "--device", daemon_.uri()};
    a.insert(a.end(), args.begin(), args.end());
    return run(a, dir_, limit);
  }
  json parse(const std::string& s) {
    try {
      return json::parse(s);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not JSON: " << s << ": " << e.what();
      return json();
    }
  }
  json installed() {
    const RunResult r = ctl({"--json", "calibration", "show"});
    EXPECT_EQ(0, r.status) << r.err;
    return parse(r.out)["calibration"];
  }

  TempDir dir_;
  Daemon daemon_;
};

double rel(double a, double b) { return std::fabs(a - b) / std::fabs(b); }

TEST_F(CtlCalibrate, CalibratesInstallsAndRollsBack) {
  // The source's own calibration (the truth) is installed at start.
  const json truth = installed();
  ASSERT_TRUE(truth.is_object()) << truth;
  RunResult r = ctl({"calibration", "rollback"});
  EXPECT_NE(0, r.status);
  EXPECT_NE(std::string::npos, r.err.find("previous_calibration: none")) << r.err;

  r = ctl({"--json", "--timeout-ms", "20000", "calibrate", "--views", "10", "--out", dir_.file("field.yml")});
  ASSERT_EQ(0, r.status) << r.err << r.out;
  const json j = parse(r.out);
  std::printf("calibrate: %s\n", r.out.c_str());
  ASSERT_TRUE(j["ok"].get<bool>()) << j;
  EXPECT_EQ(10, j["views"]);
  EXPECT_TRUE(j["installed"].get<bool>());
  EXPECT_TRUE(j["saved"].get<bool>());
  EXPECT_LE(j["epipolar_rms_px"].get<double>(), 0.3);
  EXPECT_LT(j["rms_px"].get<double>(), 0.5);
  EXPECT_GT(j["coverage"]["left_fraction"].get<double>(), 0.3);
  EXPECT_TRUE(exists(dir_.file("field.yml")));
  // The board moves on every 14 frames and blurs while it moves: some captures
  // repeat a pose or catch it moving, and are refused as such.
  EXPECT_GE(j["captures"].get<int>(), 10);

  const json got = installed();
  ASSERT_TRUE(got.is_object());
  EXPECT_NE(truth["source"], got["source"]);
  EXPECT_LT(rel(got["left"]["fx"].get<double>(), truth["left"]["fx"].get<double>()), 0.01) << got;
  EXPECT_LT(rel(got["right"]["fx"].get<double>(), truth["right"]["fx"].get<double>()), 0.01) << got;
  // Saved with its predecessor, for a rollback after a restart too.
  const std::string saved = read_text(dir_.file("cfg/config.json"));
  EXPECT_NE(std::string::npos, saved.find("\"previous_calibration\"")) << saved;

  // Rollback brings the source's calibration back; a second one undoes it.
  r = ctl({"--json", "calibration", "rollback"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_EQ(truth, installed());
  r = ctl({"calibration", "rollback", "--no-save"});
  ASSERT_EQ(0, r.status) << r.err;
  EXPECT_EQ(got, installed());

  // The device keeps the previous one: a client cannot set it.
  r = ctl({"set", "previous_calibration=none"});
  EXPECT_NE(0, r.status);
  EXPECT_NE(std::string::npos, r.err.find("previous_calibration")) << r.err;
}

TEST_F(CtlCalibrate, RefusalsNameTheOption) {
  RunResult r = ctl({"calibrate", "--board", "9x9"});
  EXPECT_EQ(2, r.status);
  EXPECT_NE(std::string::npos, r.err.find("board.inner_rows")) << r.err;
  r = ctl({"calibrate", "--board", "nine"});
  EXPECT_EQ(2, r.status);
  EXPECT_NE(std::string::npos, r.err.find("--board 'nine'")) << r.err;
  r = ctl({"calibrate", "--views", "2"});
  EXPECT_EQ(2, r.status);
  EXPECT_NE(std::string::npos, r.err.find("--views = 2 is out of range")) << r.err;
  // Too few captures for the views asked: refused with what was refused.
  r = ctl({"--timeout-ms", "20000", "calibrate", "--views", "12", "--max-captures", "3", "--interval-ms", "0"});
  EXPECT_EQ(1, r.status);
  EXPECT_NE(std::string::npos, r.err.find("views accepted in 3 captures")) << r.err;
}

}  // namespace
}  // namespace depthcue::testing
