// Tests of the replay reader (device/sim/replay.h): the dataset layouts, ground-truth
// decoding and scale, order and looping, and the errors.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "depthcue/io/cv/image_file.h"
#include "depthcue/io/file.h"
#include "depthcue/io/pfm.h"
#include "depthcue/sim/replay.h"

namespace depthcue::sim {
namespace {

namespace fs = std::filesystem;

/// A fresh folder under the system's temporary folder, removed at the end.
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ = fs::temp_directory_path() /
            ("depthcue_replay_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  std::string str() const { return path_.string(); }

 private:
  fs::path path_;
};

/// A w x h RGB image whose pixels encode (x, y, tag), so a test can tell which file
/// was loaded and that nothing is flipped.
ImageU8 pattern(int w, int h, int tag) {
  ImageU8 im(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      im.at(x, y, 0) = static_cast<std::uint8_t>(x * 3);
      im.at(x, y, 1) = static_cast<std::uint8_t>(y * 5);
      im.at(x, y, 2) = static_cast<std::uint8_t>(tag);
    }
  return im;
}

void write_rgb(const fs::path& p, int w, int h, int tag) {
  fs::create_directories(p.parent_path());
  ASSERT_TRUE(io::write_image(p.string(), pattern(w, h, tag).view()).is_ok()) << p;
}

/// A grey PNG (8 or 16 bit) whose value at (x, y) is value(x, y).
template <class F>
void write_grey_png(const fs::path& p, int w, int h, int bits, F value) {
  fs::create_directories(p.parent_path());
  if (bits == 8) {
    ImageU8 im(w, h, 1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) im.at(x, y) = static_cast<std::uint8_t>(value(x, y));
    ASSERT_TRUE(io::write_image(p.string(), im.view()).is_ok());
  } else {
    Image<std::uint16_t> im(w, h, 1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) im.at(x, y) = static_cast<std::uint16_t>(value(x, y));
    std::vector<std::uint8_t> bytes;
    ASSERT_TRUE(io::encode_image16(p.string(), im.view(), &bytes).is_ok());
    ASSERT_TRUE(io::write_file_atomically(p.string(), bytes).is_ok());
  }
}

void write_text(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

std::string shared_stereo_dir() {
  if (const char* e = std::getenv("DEPTHCUE_STEREO_DATA"); e && *e) return e;
  const std::string d = std::string(DEPTHCUE_SOURCE_DIR) + "/../shared/data/stereo";
  return fs::exists(d + "/README.md") ? d : "";
}

struct GtStats {
  double max = 0;
  double valid_fraction = 0;
};
GtStats stats(const ImageF& g) {
  GtStats s;
  long valid = 0;
  for (int y = 0; y < g.height(); ++y)
    for (int x = 0; x < g.width(); ++x)
      if (g.at(x, y) >= 0.0f) {
        ++valid;
        s.max = std::max(s.max, static_cast<double>(g.at(x, y)));
      }
  s.valid_fraction = static_cast<double>(valid) / (static_cast<double>(g.width()) * g.height());
  return s;
}

/// Mean absolute grey difference between left(x) and right(x - d) over valid GT,
/// with the GT scaled by `k` (k = 0: zero disparity).
double warp_error(const StereoFrame& f, double k) {
  double sum = 0;
  long n = 0;
  for (int y = 0; y < f.left.height(); ++y)
    for (int x = 0; x < f.left.width(); ++x) {
      const float d = f.ground_truth.at(x, y);
      if (d < 0.0f) continue;
      const long xr = std::lround(x - k * d);
      if (xr < 0 || xr >= f.left.width()) continue;
      for (int c = 0; c < 3; ++c) sum += std::fabs(f.left.at(x, y, c) - f.right.at(static_cast<int>(xr), y, c));
      n += 3;
    }
  return sum / static_cast<double>(n);
}

// --- the real datasets -----------------------------------------------------------------
TEST(Replay, CommittedMiddleburyScenes) {
  std::unique_ptr<ReplaySource> r;
  Status st;
  r = ReplaySource::open(DEPTHCUE_TEST_DATA_DIR, &st);
  ASSERT_TRUE(st.is_ok()) << st.to_string();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ(r->pair(0).name, "middlebury2003/cones");
  EXPECT_EQ(r->pair(1).name, "middlebury2003/teddy");
  EXPECT_EQ(r->pair(0).layout, "middlebury2003");
  StereoFrame f;
  ASSERT_TRUE(r->read(0, f).is_ok());
  EXPECT_EQ(f.left.width(), 450);
  EXPECT_EQ(f.left.height(), 375);
  EXPECT_EQ(f.left.channels(), 3);
  ASSERT_EQ(f.ground_truth.width(), 450);
  const GtStats s = stats(f.ground_truth);
  EXPECT_DOUBLE_EQ(s.max, 55.0);  // quarter size: value / 4 (README: max d 55)
  EXPECT_NEAR(s.valid_fraction, 0.968, 0.002);
  // Scale and direction: the GT warp matches far better than no disparity or twice it.
  const double e = warp_error(f, 1.0);
  EXPECT_LT(e, 0.5 * warp_error(f, 0.0));
  EXPECT_LT(e, 0.5 * warp_error(f, 2.0));
}

TEST(Replay, ASceneFolderGivenDirectlyIsNamedAfterItself) {
  for (const std::string& dir : {std::string(DEPTHCUE_TEST_DATA_DIR) + "/middlebury2003/cones",
                                 std::string(DEPTHCUE_TEST_DATA_DIR) + "/middlebury2003/cones/"}) {
    std::unique_ptr<ReplaySource> r;
    Status st;
    r = ReplaySource::open(dir, &st);
    ASSERT_TRUE(r) << dir << ": " << st.to_string();
    ASSERT_EQ(r->size(), 1u);
    EXPECT_EQ(r->pair(0).name, "cones") << dir;
  }
}

TEST(Replay, SharedDatasetEveryLayoutAndScale) {
  const std::string dir = shared_stereo_dir();
  if (dir.empty()) GTEST_SKIP() << "the shared stereo data (../shared/data/stereo or $DEPTHCUE_STEREO_DATA) is absent";
  std::unique_ptr<ReplaySource> r;
  Status st;
  r = ReplaySource::open(dir, &st);
  ASSERT_TRUE(st.is_ok()) << st.to_string();
  // name, width, max d, valid fraction (from the dataset README's table)
  struct Want {
    const char* name;
    int width;
    double max_d;
    double valid;
  };
  const Want want[] = {
      {"kitti2012/training/000000_10", 1226, 69.8, 0.358}, {"kitti2015/training/000000_10", 1242, 64.1, 0.191},
      {"kitti2015/training/000001_10", 1242, 78.5, 0.230}, {"middlebury2001/tsukuba", 384, 14.0, 0.793},
      {"middlebury2001/venus", 434, 19.75, 1.0},           {"middlebury2003/cones", 450, 55.0, 0.968},
      {"middlebury2003/teddy", 450, 52.75, 0.980},         {"middlebury2005/Art", 463, 74.7, 0.999},
      {"middlebury2005/Books", 463, 73.7, 0.997},          {"middlebury2005/Dolls", 463, 73.7, 0.996},
      {"middlebury2005/Laundry", 447, 77.3, 0.998},        {"middlebury2005/Reindeer", 447, 67.0, 0.995},
      {"middlebury2006/Cloth3", 626, 83.0, 0.992},         {"middlebury2014/Motorcycle", 741, 62.9, 0.979},
      {"opencv_aloe/aloe", 1282, 211.0, 0.970},  // half-size GT upsampled: full-size d = 2 x 105.5
  };
  ASSERT_EQ(r->size(), std::size(want));
  StereoFrame f;
  for (std::size_t k = 0; k < std::size(want); ++k) {
    const Want& w = want[k];
    EXPECT_EQ(r->pair(static_cast<std::int64_t>(k)).name, w.name);
    const Status rs = r->read(static_cast<std::int64_t>(k), f);
    ASSERT_TRUE(rs.is_ok()) << w.name << ": " << rs.to_string();
    EXPECT_EQ(f.left.width(), w.width) << w.name;
    ASSERT_EQ(f.ground_truth.width(), f.left.width()) << w.name;
    ASSERT_EQ(f.ground_truth.height(), f.left.height()) << w.name;
    const GtStats s = stats(f.ground_truth);
    EXPECT_NEAR(s.max, w.max_d, 0.06) << w.name;
    EXPECT_NEAR(s.valid_fraction, w.valid, 0.006) << w.name;
    // The GT is the left view's, at the right scale: it explains the right image.
    EXPECT_LT(warp_error(f, 1.0), 0.6 * warp_error(f, 0.0)) << w.name;
  }
}

// --- layouts, built in a temporary folder ----------------------------------------------
TEST(Replay, KittiLayoutWith16BitGroundTruth) {
  TempDir t;
  const fs::path d = t.path() / "kitti" / "training";
  for (const char* n : {"000000_10.png", "000001_10.png"}) {
    write_rgb(d / "image_2" / n, 40, 30, 1);
    write_rgb(d / "image_3" / n, 40, 30, 2);
  }
  // GT only for the first; value 0 = none, else d = v / 256.
  write_grey_png(d / "disp_occ_0" / "000000_10.png", 40, 30, 16, [](int x, int y) { return x == 0 ? 0 : 256 * x + y; });
  std::unique_ptr<ReplaySource> r;
  Status st;
  r = ReplaySource::open(t.str(), &st);
  ASSERT_TRUE(r) << st.to_string();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ(r->pair(0).name, "kitti/training/000000_10");
  EXPECT_EQ(r->pair(0).layout, "kitti2015");
  StereoFrame f;
  ASSERT_TRUE(r->read(0, f).is_ok());
  EXPECT_EQ(f.left.at(7, 3, 2), 1);   // the left file
  EXPECT_EQ(f.right.at(7, 3, 2), 2);  // the right file
  EXPECT_EQ(f.left.at(7, 3, 0), 21);  // x * 3: not flipped
  EXPECT_EQ(f.left.at(7, 3, 1), 15);  // y * 5
  EXPECT_FLOAT_EQ(f.ground_truth.at(0, 5), -1.0f);
  EXPECT_FLOAT_EQ(f.ground_truth.at(9, 5), (256.0f * 9 + 5) / 256.0f);
  ASSERT_TRUE(r->read(1, f).is_ok());
  EXPECT_TRUE(f.ground_truth.empty());  // no GT for this one
  EXPECT_TRUE(f.ground_truth_right.empty());
}

TEST(Replay, PlainFilesAndFoldersWithGroundTruth) {
  TempDir t;
  // <stem>_left / <stem>_right with a PFM GT.
  write_rgb(t.path() / "a" / "scene1_left.png", 32, 24, 10);
  write_rgb(t.path() / "a" / "scene1_right.png", 32, 24, 11);
  ImageF pfm(32, 24, 1);
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 32; ++x) pfm.at(x, y) = x < 2 ? std::numeric_limits<float>::infinity() : 0.5f * x;
  ASSERT_TRUE(io::write_pfm((t.path() / "a" / "scene1_disp.pfm").string(), pfm.view()).is_ok());
  // left/ + right/ folders with an 8-bit PNG GT (px) in disparity/.
  write_rgb(t.path() / "b" / "left" / "f1.png", 20, 10, 20);
  write_rgb(t.path() / "b" / "right" / "f1.png", 20, 10, 21);
  write_rgb(t.path() / "b" / "left" / "f2.jpg", 20, 10, 22);
  write_rgb(t.path() / "b" / "right" / "f2.jpg", 20, 10, 23);
  write_grey_png(t.path() / "b" / "disparity" / "f1.png", 20, 10, 8, [](int x, int) { return x; });
  std::unique_ptr<ReplaySource> r;
  Status st;
  r = ReplaySource::open(t.str(), &st);
  ASSERT_TRUE(st.is_ok()) << st.to_string();
  ASSERT_EQ(r->size(), 3u);
  EXPECT_EQ(r->pair(0).name, "a/scene1");
  EXPECT_EQ(r->pair(1).name, "b/f1");
  EXPECT_EQ(r->pair(2).name, "b/f2");
  StereoFrame f;
  ASSERT_TRUE(r->read(0, f).is_ok());
  EXPECT_EQ(f.right.at(0, 0, 2), 11);
  EXPECT_FLOAT_EQ(f.ground_truth.at(1, 3), -1.0f);  // inf = none
  EXPECT_FLOAT_EQ(f.ground_truth.at(9, 3), 4.5f);
  ASSERT_TRUE(r->read(1, f).is_ok());
  EXPECT_FLOAT_EQ(f.ground_truth.at(0, 0), -1.0f);  // 0 = none
  EXPECT_FLOAT_EQ(f.ground_truth.at(13, 0), 13.0f);
  ASSERT_TRUE(r->read(2, f).is_ok());
  EXPECT_EQ(f.left.width(), 20);
  EXPECT_TRUE(f.ground_truth.empty());
}

TEST(Replay, MiddleburyNamesScalesAndHalfSizeGroundTruth) {
  TempDir t;
  // 2001 with info.txt (scale 8) and without (GT unused, with a note).
  write_rgb(t.path() / "m2001" / "imL.png", 30, 20, 1);
  write_rgb(t.path() / "m2001" / "imR.png", 30, 20, 2);
  write_grey_png(t.path() / "m2001" / "groundtruth.png", 30, 20, 8, [](int x, int) { return 8 * x; });
  write_text(t.path() / "m2001" / "info.txt", "8\n19\n");
  write_rgb(t.path() / "m2001b" / "imL.png", 30, 20, 1);
  write_rgb(t.path() / "m2001b" / "imR.png", 30, 20, 2);
  write_grey_png(t.path() / "m2001b" / "groundtruth.png", 30, 20, 8, [](int x, int) { return 8 * x; });
  // 2005-style at third size (width 463): d = value / 3.
  write_rgb(t.path() / "m2005" / "view1.png", 463, 8, 1);
  write_rgb(t.path() / "m2005" / "view5.png", 463, 8, 2);
  write_grey_png(t.path() / "m2005" / "disp1.png", 463, 8, 8, [](int x, int) { return x % 200; });
  // <stem>L / <stem>R with a half-size disp1.png (Aloe, 1282 wide, GT 641): the half
  // map stores d at half size times 2 (s = round(1400 / 700) = 2), so at full size
  // d = 2 * value / 2 = value, upsampled by 2 (nearest).
  write_rgb(t.path() / "aloe" / "aloeL.jpg", 1400, 6, 1);
  write_rgb(t.path() / "aloe" / "aloeR.jpg", 1400, 6, 2);
  write_grey_png(t.path() / "aloe" / "disp1.png", 700, 3, 8, [](int x, int y) { return (4 * x + y) % 250; });
  std::unique_ptr<ReplaySource> r;
  Status st;
  r = ReplaySource::open(t.str(), &st);
  ASSERT_TRUE(r) << st.to_string();
  ASSERT_EQ(r->size(), 4u);
  ASSERT_EQ(r->notes().size(), 1u);
  EXPECT_NE(r->notes()[0].find("info.txt"), std::string::npos);
  EXPECT_NE(r->notes()[0].find("m2001b"), std::string::npos);
  StereoFrame f;
  // aloe, m2001, m2001b, m2005 by name.
  EXPECT_EQ(r->pair(0).name, "aloe/aloe");
  ASSERT_TRUE(r->read(0, f).is_ok());
  ASSERT_EQ(f.ground_truth.width(), 1400);
  ASSERT_EQ(f.ground_truth.height(), 6);
  EXPECT_FLOAT_EQ(f.ground_truth.at(13, 5), static_cast<float>(4 * 6 + 2));  // from (6, 2) of the half map
  ASSERT_TRUE(r->read(1, f).is_ok());
  EXPECT_FLOAT_EQ(f.ground_truth.at(5, 0), 5.0f);
  ASSERT_TRUE(r->read(2, f).is_ok());
  EXPECT_TRUE(f.ground_truth.empty());
  ASSERT_TRUE(r->read(3, f).is_ok());
  EXPECT_FLOAT_EQ(f.ground_truth.at(150, 0), 50.0f);
}

TEST(Replay, StableOrderAndLooping) {
  TempDir t;
  for (const char* s : {"c", "a", "b"}) {
    write_rgb(t.path() / (std::string(s) + "_left.png"), 16, 8, s[0]);
    write_rgb(t.path() / (std::string(s) + "_right.png"), 16, 8, s[0]);
  }
  std::unique_ptr<ReplaySource> r;
  Status st;
  r = ReplaySource::open(t.str(), &st, 10.0);
  ASSERT_TRUE(r) << st.to_string();
  ASSERT_EQ(r->size(), 3u);
  EXPECT_EQ(r->pair(0).name, "a");
  EXPECT_EQ(r->pair(1).name, "b");
  EXPECT_EQ(r->pair(2).name, "c");
  EXPECT_EQ(r->pair(3).name, "a");   // loops
  EXPECT_EQ(r->pair(-1).name, "c");  // and backwards
  StereoFrame f;
  ASSERT_TRUE(r->read(7, f).is_ok());
  EXPECT_EQ(f.left.at(0, 0, 2), 'b');
  EXPECT_EQ(f.index, 7);
  EXPECT_DOUBLE_EQ(f.scene_time_s, 0.7);
  EXPECT_TRUE(r->verify().is_ok());
}

// --- errors -----------------------------------------------------------------------------
TEST(Replay, MissingOrEmptyFolders) {
  std::unique_ptr<ReplaySource> r;
  Status st;
  r = ReplaySource::open("/nonexistent/depthcue/replay", &st);
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_NE(st.message().find("/nonexistent/depthcue/replay"), std::string::npos);
  EXPECT_EQ(r, nullptr);

  TempDir t;
  r = ReplaySource::open(t.str(), &st);
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_NE(st.message().find("no stereo pairs"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find(t.str()), std::string::npos);

  write_text(t.path() / "notes.txt", "nothing here");
  write_rgb(t.path() / "photo.png", 8, 8, 0);  // a lone image is no pair
  r = ReplaySource::open(t.str(), &st);
  EXPECT_EQ(st.code(), StatusCode::kNotFound);

  r = ReplaySource::open((t.path() / "notes.txt").string(), &st);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("not a folder"), std::string::npos);
  r = ReplaySource::open(t.str(), &st, 0.0);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r, nullptr);
}

TEST(Replay, MissingRightImageIsNamed) {
  struct Case {
    const char* left;
    const char* expected_right;
  };
  for (const Case c : {Case{"kitti/image_2/000003_10.png", "kitti/image_3/000003_10.png"},
                       Case{"mb/im2.png", "mb/im6.png"}, Case{"mb14/im0.png", "mb14/im1.png"},
                       Case{"p/x_left.png", "p/x_right.png"}, Case{"f/left/a.png", "f/right/a.png"}}) {
    TempDir t;
    write_rgb(t.path() / c.left, 8, 8, 0);
    if (std::string(c.left).rfind("kitti/", 0) == 0) fs::create_directories(t.path() / "kitti" / "image_3");
    if (std::string(c.left).rfind("f/", 0) == 0) fs::create_directories(t.path() / "f" / "right");
    std::unique_ptr<ReplaySource> r;
    Status st;
    r = ReplaySource::open(t.str(), &st);
    EXPECT_EQ(st.code(), StatusCode::kNotFound) << c.left << ": " << st.to_string();
    EXPECT_NE(st.message().find((t.path() / c.expected_right).string()), std::string::npos) << st.message();
    EXPECT_NE(st.message().find("no right image"), std::string::npos) << st.message();
  }
}

TEST(Replay, MismatchedSizesAndBadFilesFailTheRead) {
  TempDir t;
  write_rgb(t.path() / "a_left.png", 40, 30, 0);
  write_rgb(t.path() / "a_right.png", 41, 30, 0);
  write_rgb(t.path() / "b_left.png", 40, 30, 0);
  write_rgb(t.path() / "b_right.png", 40, 30, 0);
  write_grey_png(t.path() / "b_disp.png", 39, 30, 8, [](int, int) { return 1; });
  write_rgb(t.path() / "c_left.png", 40, 30, 0);
  write_text(t.path() / "c_right.png", "this is not a PNG");
  write_rgb(t.path() / "d_left.png", 40, 30, 0);
  write_rgb(t.path() / "d_right.png", 40, 30, 0);
  std::unique_ptr<ReplaySource> r;
  Status st;
  r = ReplaySource::open(t.str(), &st);
  ASSERT_TRUE(r) << st.to_string();
  ASSERT_EQ(r->size(), 4u);
  StereoFrame f;
  ASSERT_TRUE(r->read(3, f).is_ok());  // d: fine, and fills the frame
  ASSERT_FALSE(f.left.empty());

  st = r->read(0, f);
  EXPECT_EQ(st.code(), StatusCode::kBadFormat);
  EXPECT_NE(st.message().find("40x30"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("41x30"), std::string::npos) << st.message();
  EXPECT_TRUE(f.left.empty());  // never half loaded
  EXPECT_TRUE(f.right.empty());

  st = r->read(1, f);
  EXPECT_EQ(st.code(), StatusCode::kBadFormat);
  EXPECT_NE(st.message().find("b_disp.png"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("39x30"), std::string::npos) << st.message();

  st = r->read(2, f);
  EXPECT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("c_right.png"), std::string::npos) << st.message();
  EXPECT_TRUE(f.left.empty());

  EXPECT_FALSE(r->verify().is_ok());
  ASSERT_TRUE(r->read(3, f).is_ok());  // a bad pair does not poison the next read
}

}  // namespace
}  // namespace depthcue::sim
