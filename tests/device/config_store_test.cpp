// The configuration store: generations, conditional sets, validation as a whole,
// persistence with an atomic replace and a last-good copy, corrupt files.
#include "depthcue/device/config_store.h"

#include <dirent.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include "depthcue/protocol/adapter.h"
#include "service_fixture.h"

namespace depthcue::testing {
namespace {

using device::ConfigSnapshot;
using device::ConfigStore;

Status set_focus(ConfigStore& s, float m, const std::uint64_t* if_gen = nullptr,
                 std::shared_ptr<const ConfigSnapshot>* after = nullptr, std::vector<std::string>* changed = nullptr) {
  std::shared_ptr<const ConfigSnapshot> a;
  std::vector<std::string> c;
  std::string field;
  return s.update(
      [m](const protocol::DeviceConfig& cur, protocol::DeviceConfig* next, std::string*) {
        *next = cur;
        next->params.focus_distance_m = m;
        return Status::ok();
      },
      if_gen, "test", after ? after : &a, changed ? changed : &c, &field);
}

std::vector<std::string> files_in(const std::string& dir) {
  std::vector<std::string> out;
  if (DIR* d = ::opendir(dir.c_str())) {
    while (dirent* e = ::readdir(d))
      if (e->d_name[0] != '.' || (std::string(e->d_name) != "." && std::string(e->d_name) != ".."))
        out.push_back(e->d_name);
    ::closedir(d);
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(ConfigStore, GenerationGrowsWithEveryChangeOnly) {
  ConfigStore s("");
  s.load();
  EXPECT_EQ(1u, s.current()->generation);
  std::vector<std::string> paths;
  std::string who;
  s.set_listener([&](const ConfigSnapshot&, const std::vector<std::string>& p, const std::string& w) {
    paths = p;
    who = w;
  });
  std::vector<std::string> changed;
  ASSERT_TRUE(set_focus(s, 3.0f, nullptr, nullptr, &changed).is_ok());
  EXPECT_EQ(2u, s.current()->generation);
  EXPECT_EQ(std::vector<std::string>{"focus.distance_m"}, changed);
  EXPECT_EQ(changed, paths);
  EXPECT_EQ("test", who);
  paths.clear();
  ASSERT_TRUE(set_focus(s, 3.0f).is_ok());  // no change
  EXPECT_EQ(2u, s.current()->generation);
  EXPECT_TRUE(paths.empty()) << "no event for a change that changes nothing";
  std::shared_ptr<const ConfigSnapshot> after;
  ASSERT_TRUE(s.reset("test", &after).is_ok());
  EXPECT_EQ(3u, after->generation);
  EXPECT_FLOAT_EQ(protocol::DeviceConfig{}.params.focus_distance_m, after->config.params.focus_distance_m);
}

TEST(ConfigStore, ConditionalSetRefusesAStaleGeneration) {
  ConfigStore s("");
  s.load();
  const std::uint64_t g = s.current()->generation;
  ASSERT_TRUE(set_focus(s, 2.0f, &g).is_ok());
  Status st = set_focus(s, 9.0f, &g);  // made against the old generation
  EXPECT_EQ(StatusCode::kAborted, st.code());
  EXPECT_NE(std::string::npos, st.message().find("generation is " + std::to_string(g + 1))) << st.message();
  EXPECT_FLOAT_EQ(2.0f, s.current()->config.params.focus_distance_m);
}

TEST(ConfigStore, ARefusedChangeLeavesEverythingAsItWas) {
  ConfigStore s("");
  s.load();
  const auto before = s.current();
  Status st = set_focus(s, -1.0f);
  EXPECT_EQ(StatusCode::kInvalidArgument, st.code());
  EXPECT_EQ(before, s.current()) << "the snapshot itself must be the same object";
  s.set_validator([](const protocol::DeviceConfig& c, std::string* field) {
    *field = "focus.distance_m";
    return c.params.focus_distance_m > 50 ? Status(StatusCode::kUnavailable, "too far for this lens") : Status::ok();
  });
  EXPECT_EQ(StatusCode::kUnavailable, set_focus(s, 60.0f).code());
  EXPECT_EQ(before, s.current());
}

TEST(ConfigStore, SavedConfigurationSurvivesARestart) {
  TempDir dir;
  {
    ConfigStore s(dir.path());
    s.load();
    EXPECT_NE(std::string::npos, s.origin().find("defaults")) << s.origin();
    ASSERT_TRUE(set_focus(s, 7.5f).is_ok());
    std::string path;
    std::uint64_t gen = 0;
    ASSERT_TRUE(s.save(&path, &gen).is_ok());
    EXPECT_EQ(dir.file("config.json"), path);
    EXPECT_EQ(2u, gen);
  }
  // Only the two files: no temporary file is left behind.
  EXPECT_EQ((std::vector<std::string>{"config.json", "config.last-good.json"}), files_in(dir.path()));
  EXPECT_EQ(read_text(dir.file("config.json")), read_text(dir.file("config.last-good.json")));
  ConfigStore s2(dir.path());
  s2.load();
  EXPECT_FLOAT_EQ(7.5f, s2.current()->config.params.focus_distance_m);
  EXPECT_EQ(0u, s2.origin().find("saved")) << s2.origin();
  EXPECT_TRUE(s2.load_warnings().empty());
}

TEST(ConfigStore, TheRefinementAndTheTemporalFilterSurviveARestart) {
  TempDir dir;
  {
    ConfigStore s(dir.path());
    s.load();
    std::shared_ptr<const ConfigSnapshot> a;
    std::vector<std::string> changed;
    std::string field;
    ASSERT_TRUE(s.update(
                     [](const protocol::DeviceConfig& cur, protocol::DeviceConfig* n, std::string*) {
                       *n = cur;
                       n->params.refinement = Refinement::kPaper;
                       n->params.fill_median.radius = 4;
                       n->temporal.enabled = false;
                       n->temporal.filter.a_max = 0.75f;
                       n->temporal.filter.max_hold_frames = 2;
                       return Status::ok();
                     },
                     nullptr, "test", &a, &changed, &field)
                    .is_ok());
    EXPECT_EQ((std::vector<std::string>{"refinement.mode", "refinement.fill_median.radius_px", "temporal.enabled",
                                        "temporal.a_max", "temporal.max_hold_frames"}),
              changed);
    ASSERT_TRUE(s.save(nullptr, nullptr).is_ok());
  }
  const std::string text = read_text(dir.file("config.json"));
  for (const char* key : {"\"REFINEMENT_MODE_PAPER\"", "\"radius_px\": 4", "\"temporal\"", "\"a_max\": 0.75"})
    EXPECT_NE(std::string::npos, text.find(key)) << key << " in\n" << text;
  ConfigStore s2(dir.path());
  s2.load();
  EXPECT_EQ(0u, s2.origin().find("saved")) << s2.origin();
  const auto& c = s2.current()->config;
  EXPECT_EQ(Refinement::kPaper, c.params.refinement);
  EXPECT_EQ(4, c.params.fill_median.radius);
  EXPECT_FALSE(c.temporal.enabled);
  EXPECT_FLOAT_EQ(0.75f, c.temporal.filter.a_max);
  EXPECT_EQ(2, c.temporal.filter.max_hold_frames);
  EXPECT_EQ(TemporalFilterParams{}.confirm_frames, c.temporal.filter.confirm_frames);
  // A file with an out-of-range value there is unusable, naming the field.
  TempDir bad;
  write_text(bad.file("config.json"), R"({"config": {"temporal": {"tau_disparity_px2": 0}}})");
  ConfigStore s3(bad.path());
  s3.load();
  EXPECT_EQ(0u, s3.origin().find("defaults")) << s3.origin();
  EXPECT_NE(std::string::npos, s3.origin().find("temporal.tau_disparity_px2 = 0")) << s3.origin();
  EXPECT_TRUE(s3.current()->config.temporal.enabled);
}

struct Corruption {
  const char* name;
  std::function<std::string(const std::string& good)> make;
};

class ConfigStoreCorrupt : public ::testing::TestWithParam<int> {};

std::vector<Corruption> corruptions() {
  return {
      {"garbage", [](const std::string&) { return std::string("\x7f" "ELF\x02\x01 not json"); }},
      {"empty", [](const std::string&) { return std::string(); }},
      {"truncated", [](const std::string& g) { return g.substr(0, g.size() / 2); }},
      {"out-of-range value",
       [](const std::string& g) {
         std::string s = g;
         const auto p = s.find("\"aperture_mm\": ");
         return s.replace(p, std::string("\"aperture_mm\": 8").size(), "\"aperture_mm\": -5");
       }},
      {"unknown key", [](const std::string&) { return std::string(R"({"config":{"focus":{"colour":"red"}}})"); }},
      {"wrong type", [](const std::string&) { return std::string(R"({"config":{"decomposition":{"levels":"many"}}})"); }},
  };
}

TEST_P(ConfigStoreCorrupt, ACorruptFileFallsBackToTheLastGoodOne) {
  const auto k = corruptions()[static_cast<std::size_t>(GetParam())];
  SCOPED_TRACE(k.name);
  TempDir dir;
  {
    ConfigStore s(dir.path());
    s.load();
    std::shared_ptr<const ConfigSnapshot> a;
    std::vector<std::string> c;
    std::string f;
    ASSERT_TRUE(s.update(
                     [](const protocol::DeviceConfig& cur, protocol::DeviceConfig* n, std::string*) {
                       *n = cur;
                       n->params.focus_distance_m = 4.25f;
                       n->params.aperture_mm = 8.0f;
                       return Status::ok();
                     },
                     nullptr, "t", &a, &c, &f)
                    .is_ok());
    ASSERT_TRUE(s.save(nullptr, nullptr).is_ok());
  }
  const std::string good = read_text(dir.file("config.json"));
  const std::string bad = k.make(good);
  write_text(dir.file("config.json"), bad);
  ConfigStore s(dir.path());
  s.load();  // never throws, never fails
  EXPECT_FLOAT_EQ(4.25f, s.current()->config.params.focus_distance_m) << s.origin();
  EXPECT_EQ(0u, s.origin().find("last-good")) << s.origin();
  EXPECT_NE(std::string::npos, s.origin().find("config.json is unusable")) << s.origin();
  ASSERT_FALSE(s.load_warnings().empty());
  // The bad file is kept for inspection, out of the way.
  EXPECT_EQ(bad, read_text(dir.file("config.json.corrupt")));
  EXPECT_FALSE(exists(dir.file("config.json")));
  // The next save writes a good file again.
  ASSERT_TRUE(s.save(nullptr, nullptr).is_ok());
  ConfigStore s3(dir.path());
  s3.load();
  EXPECT_EQ(0u, s3.origin().find("saved")) << s3.origin();
}

INSTANTIATE_TEST_SUITE_P(Kinds, ConfigStoreCorrupt, ::testing::Range(0, 6));

TEST(ConfigStore, BothFilesCorruptMeansDefaultsAndSaysSo) {
  TempDir dir;
  write_text(dir.file("config.json"), "{{{");
  write_text(dir.file("config.last-good.json"), "also bad");
  ConfigStore s(dir.path());
  s.load();
  EXPECT_EQ(0u, s.origin().find("defaults")) << s.origin();
  EXPECT_NE(std::string::npos, s.origin().find("config.last-good.json is unusable")) << s.origin();
  EXPECT_FLOAT_EQ(protocol::DeviceConfig{}.params.focus_distance_m, s.current()->config.params.focus_distance_m);
  EXPECT_GE(s.load_warnings().size(), 2u);
}

TEST(ConfigStore, AFileMissingKeysTakesTheDefaultsForThem) {
  TempDir dir;
  write_text(dir.file("config.json"), R"({"config": {"focus": {"distance_m": 12}}})");
  ConfigStore s(dir.path());
  s.load();
  EXPECT_EQ(0u, s.origin().find("saved")) << s.origin();
  EXPECT_FLOAT_EQ(12.0f, s.current()->config.params.focus_distance_m);
  EXPECT_EQ(protocol::DeviceConfig{}.params.levels, s.current()->config.params.levels);
}

TEST(ConfigStore, ASavedConfigurationThisDeviceCannotServeGivesDefaults) {
  TempDir dir;
  write_text(dir.file("config.json"), R"({"config": {"stereo": {"source": "DISPARITY_SOURCE_MATCHER"}}})");
  ConfigStore s(dir.path());
  s.set_validator([](const protocol::DeviceConfig& c, std::string* field) {
    *field = "stereo.source";
    return c.stereo.source == protocol::DisparitySource::kMatcher ? Status(StatusCode::kUnavailable, "no matcher here")
                                                               : Status::ok();
  });
  s.load();
  EXPECT_EQ(protocol::DisparitySource::kAuto, s.current()->config.stereo.source);
  EXPECT_NE(std::string::npos, s.origin().find("no matcher here")) << s.origin();
}

TEST(ConfigStore, SaveErrorsNameThePathAndChangeNothing) {
  ConfigStore none("");
  EXPECT_EQ(StatusCode::kFailedPrecondition, none.save(nullptr, nullptr).code());
  ConfigStore s("/nonexistent-depthcue-dir/sub");
  s.load();
  ASSERT_TRUE(set_focus(s, 3.0f).is_ok());
  Status st = s.save(nullptr, nullptr);
  EXPECT_FALSE(st.is_ok());
  EXPECT_NE(std::string::npos, st.message().find("/nonexistent-depthcue-dir/sub")) << st.message();
  EXPECT_FLOAT_EQ(3.0f, s.current()->config.params.focus_distance_m);
}

TEST(ConfigStore, TheFileIsProtobufJsonWithProtoFieldNames) {
  TempDir dir;
  ConfigStore s(dir.path());
  s.load();
  ASSERT_TRUE(s.save(nullptr, nullptr).is_ok());
  const std::string text = read_text(dir.file("config.json"));
  for (const char* key : {"\"format_version\": 1", "\"distance_m\"", "\"aperture_mm\"", "\"gamma\"", "\"saved_at_utc\"",
                          "\"firmware_version\""})
    EXPECT_NE(std::string::npos, text.find(key)) << key << " in\n" << text;
}

}  // namespace
}  // namespace depthcue::testing
