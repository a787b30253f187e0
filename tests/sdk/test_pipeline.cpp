// The DepthCuePipeline interface of the CPU backend: argument checks, 8-bit
// pass-through, no allocation in the per-frame path, backend selection and the
// registry backends join.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "depthcue/backends.h"
#include "depthcue/pipeline.h"
#include "test_util.h"

#include "../common/count_allocations.h"  // this binary counts its allocations

namespace depthcue {
namespace {

struct Frame {
  ImageU8 rgb;
  ImageF disparity;
  ImageU8 out;
  ImageF refined;
  Frame(int w, int h, unsigned seed) : rgb(test::pattern_rgb(w, h, seed)), disparity(w, h), out(w, h, 3), refined(w, h) {
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) disparity.at(x, y) = (x + y) % 17 == 0 ? -1.0f : 10.0f + 30.0f * x / w;
    out.fill(0xAB);
    refined.fill(-123.0f);
  }
  FrameInput in() const { return {rgb.cview(), disparity.cview()}; }
  FrameOutput outputs() { return {out.view(), refined.view()}; }
};

TEST(CpuPipeline, EffectsNonePassesTheImageThroughExactly) {
  Frame f(73, 51, 1);
  auto pipe = make_cpu_pipeline();
  ASSERT_TRUE(pipe->configure(73, 51).is_ok());
  Params p;
  p.effects = {false, false, false, false};
  ASSERT_TRUE(pipe->process(f.in(), p, f.outputs(), nullptr).is_ok());
  for (int y = 0; y < 51; ++y)
    for (int x = 0; x < 73 * 3; ++x) ASSERT_EQ(f.out.row(y)[x], f.rgb.row(y)[x]) << x / 3 << "," << y;
}

TEST(CpuPipeline, WritesEveryOutputPixel) {
  Frame f(37, 29, 2);
  auto pipe = make_cpu_pipeline();
  Params p;
  FrameTimings t;
  ASSERT_TRUE(pipe->process(f.in(), p, f.outputs(), &t).is_ok());
  for (int y = 0; y < 29; ++y)
    for (int x = 0; x < 37; ++x) {
      ASSERT_NE(f.refined.at(x, y), -123.0f);
      ASSERT_GE(f.refined.at(x, y), 0.0f);  // dense: holes are single pixels
    }
  EXPECT_GE(t.count, 4);
  EXPECT_GT(t.total_ms, 0.0);
  EXPECT_NE(t.to_string().find("eaaw_decompose"), std::string::npos);
}

TEST(CpuPipeline, BadParametersAreRefusedAndNothingIsWritten) {
  Frame f(20, 10, 3);
  auto pipe = make_cpu_pipeline();
  Params p;
  p.levels = 0;
  const Status s = pipe->process(f.in(), p, f.outputs(), nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("levels"), std::string::npos);
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 60; ++x) ASSERT_EQ(f.out.row(y)[x], 0xAB);
}

TEST(CpuPipeline, MismatchedViewsAreRefused) {
  Frame f(20, 10, 4);
  auto pipe = make_cpu_pipeline();
  ImageF small(19, 10);
  FrameInput in{f.rgb.cview(), small.cview()};
  Status s = pipe->process(in, Params{}, f.outputs(), nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("disparity"), std::string::npos) << s.message();
  ImageU8 grey(20, 10, 1);
  s = pipe->process({grey.cview(), f.disparity.cview()}, Params{}, f.outputs(), nullptr);
  EXPECT_NE(s.message().find("channels"), std::string::npos) << s.message();
  ImageU8 out_small(10, 10, 3);
  s = pipe->process(f.in(), Params{}, {out_small.view(), {}}, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(pipe->configure(0, 5).code() == StatusCode::kInvalidArgument);
}

TEST(CpuPipeline, SecondFrameOfTheSameSizeAllocatesNothing) {
  Frame a(96, 64, 5), b(96, 64, 6);
  auto pipe = make_cpu_pipeline();
  ASSERT_TRUE(pipe->configure(96, 64).is_ok());
  Params p;
  p.levels = kMaxLevels;
  FrameTimings t;
  ASSERT_TRUE(pipe->process(a.in(), p, a.outputs(), &t).is_ok());  // first frame: buffers grow
  const long long before = depthcue::testing::allocations();
  ASSERT_TRUE(pipe->process(b.in(), p, b.outputs(), &t).is_ok());
  p.levels = 3;  // fewer levels: still no allocation
  p.focus_disparity_px = 33.0f;
  ASSERT_TRUE(pipe->process(a.in(), p, a.outputs(), &t).is_ok());
  EXPECT_EQ(depthcue::testing::allocations() - before, 0);
}

TEST(CpuPipeline, IsDeterministic) {
  Frame a(64, 48, 7), b(64, 48, 7);
  auto p1 = make_cpu_pipeline();
  auto p2 = make_cpu_pipeline();
  ASSERT_TRUE(p1->process(a.in(), Params{}, a.outputs(), nullptr).is_ok());
  ASSERT_TRUE(p2->process(b.in(), Params{}, b.outputs(), nullptr).is_ok());
  for (int y = 0; y < 48; ++y) ASSERT_EQ(0, std::memcmp(a.out.row(y), b.out.row(y), 64 * 3));
}

TEST(Backends, ParseAndSelect) {
  Backend b;
  EXPECT_TRUE(parse_backend("cpu", &b).is_ok());
  EXPECT_EQ(b, Backend::kCpu);
  EXPECT_TRUE(parse_backend("auto", &b).is_ok());
  const Status bad = parse_backend("gpu", &b);
  EXPECT_EQ(bad.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("gpu"), std::string::npos);

  Status s;
  std::string note;
  auto cpu = make_pipeline(Backend::kCpu, &s, &note);
  ASSERT_TRUE(cpu);
  EXPECT_STREQ(cpu->name(), "cpu");
  // auto always yields a working pipeline: CUDA where it works, else the CPU with a note.
  auto any = make_pipeline(Backend::kAuto, &s, &note);
  ASSERT_TRUE(any);
  EXPECT_TRUE(s.is_ok());
  if (std::string(any->name()) == "cpu") {
    EXPECT_NE(note.find("CPU"), std::string::npos) << note;
  }
  // cuda either works or says clearly why not.
  auto gpu = make_pipeline(Backend::kCuda, &s, &note);
  if (!gpu) {
    EXPECT_EQ(s.code(), StatusCode::kUnavailable);
    EXPECT_FALSE(s.message().empty());
  }
}

// The registry that backend libraries join (depthcue/backends.h): this binary links
// no CUDA backend, so a stand-in takes the kCuda slot, and the test gives it back.
std::unique_ptr<DepthCuePipeline> refusing_backend(Status* why) {
  *why = {StatusCode::kUnavailable, "stand-in: no GPU here"};
  return nullptr;
}
std::unique_ptr<DepthCuePipeline> cpu_standing_in(Status* why) {
  *why = Status::ok();
  return make_cpu_pipeline();
}

TEST(Backends, ARegisteredBackendIsWhatCudaAndAutoMake) {
  ASSERT_FALSE(has_pipeline_backend(Backend::kCuda)) << "this binary links no CUDA backend";
  EXPECT_TRUE(has_pipeline_backend(Backend::kCpu));
  // kCpu is built in and kAuto is a choice: neither can be replaced.
  EXPECT_FALSE(register_pipeline_backend(Backend::kCpu, &cpu_standing_in));
  EXPECT_FALSE(register_pipeline_backend(Backend::kAuto, &cpu_standing_in));

  Status s;
  std::string note;
  auto none = make_pipeline(Backend::kCuda, &s, &note);
  EXPECT_EQ(none, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  EXPECT_NE(s.message().find("no CUDA backend"), std::string::npos) << s.message();

  // A backend that cannot run here: its own reason reaches the caller, and auto
  // falls back to the CPU saying that reason once.
  ASSERT_TRUE(register_pipeline_backend(Backend::kCuda, &refusing_backend));
  EXPECT_TRUE(built_with_cuda());
  EXPECT_EQ(make_pipeline(Backend::kCuda, &s, &note), nullptr);
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  EXPECT_EQ(s.message(), "stand-in: no GPU here");
  auto fallback = make_pipeline(Backend::kAuto, &s, &note);
  ASSERT_TRUE(fallback);
  EXPECT_TRUE(s.is_ok());
  EXPECT_STREQ(fallback->name(), "cpu");
  EXPECT_NE(note.find("stand-in: no GPU here"), std::string::npos) << note;

  // A backend that runs: cuda and auto both make it, and auto says nothing.
  ASSERT_TRUE(register_pipeline_backend(Backend::kCuda, &cpu_standing_in));
  auto made = make_pipeline(Backend::kCuda, &s, &note);
  ASSERT_TRUE(made) << s.to_string();
  auto chosen = make_pipeline(Backend::kAuto, &s, &note);
  ASSERT_TRUE(chosen);
  EXPECT_TRUE(note.empty()) << note;

  ASSERT_TRUE(register_pipeline_backend(Backend::kCuda, nullptr));  // back to none
  EXPECT_FALSE(has_pipeline_backend(Backend::kCuda));
}

}  // namespace
}  // namespace depthcue
