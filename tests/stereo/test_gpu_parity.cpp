// GPU (label gpu): our CUDA SGM held to the scalar reference, stage by stage,
// exactly: census, costs, the forward sweep's sum S_f, the total S, winner-takes-
// all (k*, the right view's argmin), the raw and final float maps and the
// confidence, on odd sizes, with device pitch != width, for every disparity
// width, both census types, 4 and 8 paths, adaptive P2, negative minimum
// disparities, 8/16-bit and RGB input, 8- and 16-bit horizontal path volumes,
// and launch shapes that force many narrow strips and hand-overs. Runs are repeated to catch races. The bilinear remap is
// held to the reference remap. Skips where no GPU is present.
#include <gtest/gtest.h>

#include <cuda_runtime_api.h>

#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "depthcue/cuda/stereo/gpu_sgm.h"
#include "depthcue/pixel_formulas.h"
#include "depthcue/stereo/rectification.h"
#include "depthcue/stereo/sgm_reference.h"
#include "depthcue/stereo/stereo_matcher.h"
#include "stereo_test_util.h"

namespace depthcue::cuda::stereo {
namespace {

namespace st = depthcue::stereo;
using st::test::first_difference;

bool have_gpu() {
  int n = 0;
  if (cudaGetDeviceCount(&n) != cudaSuccess || n == 0) {
    cudaGetLastError();
    return false;
  }
  return true;
}

#define REQUIRE_GPU() \
  if (!have_gpu()) GTEST_SKIP() << "no CUDA device"

#define CUDA_OK(expr) ASSERT_EQ((expr), cudaSuccess) << #expr << ": " << cudaGetErrorString(cudaGetLastError())

// A device copy of a host image with a pitch wider than the row.
struct DeviceCopy {
  void* ptr = nullptr;
  std::size_t pitch = 0;
  ~DeviceCopy() {
    if (ptr) cudaFree(ptr);
  }
};
void upload(const st::StereoImage& im, DeviceCopy* d) {
  const std::size_t row = static_cast<std::size_t>(im.width) * st::bytes_per_pixel(im.type);
  d->pitch = (row + 64 + 255) / 256 * 256;  // pitch != width, aligned
  ASSERT_EQ(cudaMalloc(&d->ptr, d->pitch * im.height), cudaSuccess);
  ASSERT_EQ(cudaMemcpy2D(d->ptr, d->pitch, im.data, im.stride_bytes, row, im.height, cudaMemcpyHostToDevice),
            cudaSuccess);
}
template <typename T>
std::vector<T> download(const T* dev, std::size_t n) {
  std::vector<T> h(n);
  EXPECT_EQ(cudaMemcpy(h.data(), dev, n * sizeof(T), cudaMemcpyDeviceToHost), cudaSuccess);
  return h;
}

struct Case {
  std::string name;
  int width, height;
  st::SgmParams params;
  st::PixelType type = st::PixelType::kGrey8;
  SweepTuning tuning{};
  int far = 6, near = 17;
};

void run_one(const Case& c) {
  SCOPED_TRACE(c.name);
  // The synthetic pair, as grey8, grey16 or RGB.
  auto pair = st::test::make_pair(c.width, c.height, c.far, c.near, 1234u + static_cast<unsigned>(c.width));
  ImageU8 l8 = ImageU8::copy_of(pair.left.view()), r8 = ImageU8::copy_of(pair.right.view());
  ImageU8 lc(c.width, c.height, 3), rc(c.width, c.height, 3);
  Image<std::uint16_t> l16(c.width, c.height, 1), r16(c.width, c.height, 1);
  std::mt19937 rng(7);
  for (int y = 0; y < c.height; ++y)
    for (int x = 0; x < c.width; ++x) {
      const int a = pair.left.at(x, y), b = pair.right.at(x, y);
      l16.at(x, y) = static_cast<std::uint16_t>(a * 257 + (rng() % 200));
      r16.at(x, y) = static_cast<std::uint16_t>(b * 257 + (rng() % 200));
      lc.at(x, y, 0) = static_cast<std::uint8_t>(a);
      lc.at(x, y, 1) = static_cast<std::uint8_t>(255 - a);
      lc.at(x, y, 2) = static_cast<std::uint8_t>((a * 7) & 255);
      rc.at(x, y, 0) = static_cast<std::uint8_t>(b);
      rc.at(x, y, 1) = static_cast<std::uint8_t>(255 - b);
      rc.at(x, y, 2) = static_cast<std::uint8_t>((b * 7) & 255);
    }
  st::StereoImage L, R;
  if (c.type == st::PixelType::kGrey8) {
    L = st::StereoImage::from(l8.view());
    R = st::StereoImage::from(r8.view());
  } else if (c.type == st::PixelType::kGrey16) {
    L = st::StereoImage::from(l16.view());
    R = st::StereoImage::from(r16.view());
  } else {
    L = st::StereoImage::from(lc.view());
    R = st::StereoImage::from(rc.view());
  }
  // Reference, keeping every intermediate.
  st::ref::Intermediates ref;
  ImageF ref_disp, ref_conf;
  ASSERT_TRUE(st::ref::compute(L, R, c.params, &ref_disp, &ref_conf, &ref).is_ok());

  DeviceCopy dl, dr;
  upload(L, &dl);
  upload(R, &dr);
  GpuSgm sgm;
  const Status init = sgm.initialize(c.params, c.width, c.height, c.tuning);
  ASSERT_TRUE(init.is_ok()) << init.to_string();
  const int W = c.width, H = c.height, n = c.params.num_disparities, P = sgm.padded_disparities();
  const std::size_t px = static_cast<std::size_t>(W) * H;
  std::uint16_t* dump = nullptr;
  CUDA_OK(cudaMalloc(reinterpret_cast<void**>(&dump), px * P * 2));
  sgm.set_sum_dump(dump);
  float *dd = nullptr, *dc = nullptr;
  std::size_t dpitch = 0, cpitch = 0;
  CUDA_OK(cudaMallocPitch(reinterpret_cast<void**>(&dd), &dpitch, (W + 7) * sizeof(float), H));
  CUDA_OK(cudaMallocPitch(reinterpret_cast<void**>(&dc), &cpitch, (W + 7) * sizeof(float), H));
  const DeviceImage DL{dl.ptr, dl.pitch, W, H, c.type}, DR{dr.ptr, dr.pitch, W, H, c.type};

  std::vector<float> first_disp;
  for (int rep = 0; rep < 3; ++rep) {
    SCOPED_TRACE("run " + std::to_string(rep));
    // Poison the outputs and the volumes the tests read (every element must be
    // written again in every run, so a missing join between streams shows in any
    // run, not only the first).
    CUDA_OK(cudaMemset(dd, 0x7F, dpitch * H));
    CUDA_OK(cudaMemset(dc, 0x7F, cpitch * H));
    CUDA_OK(cudaMemset(dump, 0xFF, px * P * 2));
    {
      const auto pre = sgm.intermediates();
      if (pre.forward_sum) {
        CUDA_OK(cudaMemset(const_cast<std::uint16_t*>(pre.forward_sum), 0xFF, px * P * 2));
      }
      for (int d = 0; d < c.params.paths && pre.path_costs[d]; ++d) {
        CUDA_OK(cudaMemset(const_cast<unsigned char*>(pre.path_costs[d]), 0xFF, px * P * pre.path_bytes));
      }
      if (pre.backward_sum) {
        CUDA_OK(cudaMemset(const_cast<std::uint16_t*>(pre.backward_sum), 0xFF, px * P * 2));
      }
    }
    const Status s = sgm.run(DL, DR, dd, dpitch, dc, cpitch, nullptr);
    ASSERT_TRUE(s.is_ok()) << s.to_string();
    CUDA_OK(cudaDeviceSynchronize());
    const auto im = sgm.intermediates();

    // Census.
    auto cl = download(im.census_left, px), cr = download(im.census_right, px);
    std::vector<std::uint64_t> rcl(px), rcr(px);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        rcl[static_cast<std::size_t>(y) * W + x] = ref.census_left.at(x, y);
        rcr[static_cast<std::size_t>(y) * W + x] = ref.census_right.at(x, y);
      }
    ASSERT_EQ(first_difference(cl.data(), rcl.data(), px, W), "") << "census left";
    ASSERT_EQ(first_difference(cr.data(), rcr.data(), px, W), "") << "census right";

    // Costs (the kernels' cost function on the GPU's census).
    if (rep == 0) {
      std::uint8_t* dcost = nullptr;
      CUDA_OK(cudaMalloc(reinterpret_cast<void**>(&dcost), px * n));
      ASSERT_TRUE(compute_cost_volume(im.census_left, im.census_right, W, H, c.params.min_disparity, n,
                                      st::census_max_cost(c.params.census), dcost, nullptr)
                      .is_ok());
      auto cost = download(dcost, px * n);
      cudaFree(dcost);
      ASSERT_EQ(first_difference(cost.data(), ref.cost.v.data(), px * n, W, n), "") << "costs";
    }

    // S_f (strips) or every path's own costs (path lines), and S (the GPU's volumes
    // are padded to P disparities).
    const bool lines = sgm.tuning().aggregation == Aggregation::kPathLines;
    ASSERT_EQ(im.forward_sum == nullptr, lines) << "a forward sum exactly with the strips";
    ASSERT_EQ(im.path_costs[0] != nullptr, lines) << "path volumes exactly with the path lines";
    auto stot = download(dump, px * P);
    std::vector<std::uint16_t> st_n(px * n);
    for (std::size_t i = 0; i < px; ++i)
      for (int k = 0; k < n; ++k) st_n[i * n + k] = stot[i * P + k];
    const std::size_t nv = px * n;
    if (lines) {
      const st::ref::PathDir* dirs = c.params.paths == 8 ? st::ref::kPaths8 : st::ref::kPaths4;
      const bool is16 = c.type == st::PixelType::kGrey16;
      ASSERT_EQ(im.path_bytes, st::census_max_cost(c.params.census) + c.params.p2 <= 255 ? 1 : 2);
      for (int d = 0; d < c.params.paths; ++d) {
        st::ref::Volume<std::uint16_t> one;
        st::ref::aggregate(ref.cost, ref.grey_left, is16, c.params, &dirs[d], 1, &one);
        std::vector<std::uint16_t> got(nv);
        if (im.path_bytes == 1) {
          auto v = download(im.path_costs[d], px * P);
          for (std::size_t i = 0; i < px; ++i)
            for (int k = 0; k < n; ++k) got[i * n + k] = v[i * P + k];
        } else {
          auto v = download(reinterpret_cast<const std::uint16_t*>(im.path_costs[d]), px * P);
          for (std::size_t i = 0; i < px; ++i)
            for (int k = 0; k < n; ++k) got[i * n + k] = v[i * P + k];
        }
        ASSERT_EQ(first_difference(got.data(), one.v.data(), nv, W, n), "")
            << "path " << d << " (" << dirs[d].dx << ", " << dirs[d].dy << ")";
      }
      ASSERT_EQ(first_difference(st_n.data(), ref.sum.v.data(), nv, W, n), "") << "total sum S";
    } else {
      auto sf = download(im.forward_sum, px * P);
      std::vector<std::uint16_t> sf_n(px * n);
      for (std::size_t i = 0; i < px; ++i)
        for (int k = 0; k < n; ++k) sf_n[i * n + k] = sf[i * P + k];
      // With the horizontal paths beside the strips, the strips leave them out:
      // S_f = (forward paths) - H->, S_b = (backward paths) - H<-.
      const bool with_h = sgm.tuning().passes == PassOrder::kConcurrentWithHorizontal;
      std::vector<std::uint16_t> ref_sf = ref.forward_sum.v;
      std::vector<std::uint16_t> ref_sb(nv);
      for (std::size_t i = 0; i < nv; ++i)
        ref_sb[i] = static_cast<std::uint16_t>(ref.sum.v[i] - ref.forward_sum.v[i]);
      if (with_h) {
        const st::ref::PathDir* dirs = c.params.paths == 8 ? st::ref::kPaths8 : st::ref::kPaths4;
        const bool is16 = c.type == st::PixelType::kGrey16;
        st::ref::Volume<std::uint16_t> h_fwd, h_bwd;
        st::ref::aggregate(ref.cost, ref.grey_left, is16, c.params, &dirs[0], 1, &h_fwd);
        st::ref::aggregate(ref.cost, ref.grey_left, is16, c.params, &dirs[c.params.paths / 2], 1, &h_bwd);
        for (std::size_t i = 0; i < nv; ++i) {
          ref_sf[i] = static_cast<std::uint16_t>(ref_sf[i] - h_fwd.v[i]);
          ref_sb[i] = static_cast<std::uint16_t>(ref_sb[i] - h_bwd.v[i]);
        }
      }
      ASSERT_EQ(first_difference(sf_n.data(), ref_sf.data(), nv, W, n), "")
          << (with_h ? "forward sum S_f without H->" : "forward sum S_f");
      ASSERT_EQ(first_difference(st_n.data(), ref.sum.v.data(), nv, W, n), "") << "total sum S";
      // Concurrent passes: the backward pass's own sum S_b = S - S_f.
      if (im.backward_sum) {
        auto sb = download(im.backward_sum, px * P);
        std::vector<std::uint16_t> sb_n(nv);
        for (std::size_t i = 0; i < px; ++i)
          for (int k = 0; k < n; ++k) sb_n[i * n + k] = sb[i * P + k];
        ASSERT_EQ(first_difference(sb_n.data(), ref_sb.data(), nv, W, n), "")
            << (with_h ? "backward sum S_b without H<-" : "backward sum S_b");
      }
      ASSERT_EQ(im.backward_sum != nullptr, passes_side_by_side(sgm.tuning().passes))
          << "a backward sum exactly with concurrent passes";
    }

    // Winner-takes-all.
    auto best = download(im.best, px), rb = download(im.right_best, px);
    auto rd = download(im.raw_disparity, px), rconf = download(im.raw_confidence, px);
    std::vector<std::int16_t> ref_best(px), ref_rb(px);
    std::vector<float> ref_rd(px), ref_rc(px);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * W + x;
        ref_best[i] = ref.wta.best.at(x, y);
        ref_rb[i] = ref.wta.right_best.at(x, y);
        ref_rd[i] = ref.wta.disparity.at(x, y);
        ref_rc[i] = ref.wta.confidence.at(x, y);
      }
    ASSERT_EQ(first_difference(best.data(), ref_best.data(), px, W), "") << "winner-takes-all k*";
    ASSERT_EQ(first_difference(rb.data(), ref_rb.data(), px, W), "") << "right view argmin";
    ASSERT_EQ(first_difference(rd.data(), ref_rd.data(), px, W), "") << "raw disparity";
    ASSERT_EQ(first_difference(rconf.data(), ref_rc.data(), px, W), "") << "raw confidence";

    // Final maps (LR check, median).
    std::vector<float> od(px), oc(px), ed(px), ec(px);
    CUDA_OK(cudaMemcpy2D(od.data(), W * sizeof(float), dd, dpitch, W * sizeof(float), H, cudaMemcpyDeviceToHost));
    CUDA_OK(cudaMemcpy2D(oc.data(), W * sizeof(float), dc, cpitch, W * sizeof(float), H, cudaMemcpyDeviceToHost));
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        ed[static_cast<std::size_t>(y) * W + x] = ref_disp.at(x, y);
        ec[static_cast<std::size_t>(y) * W + x] = ref_conf.at(x, y);
      }
    ASSERT_EQ(first_difference(od.data(), ed.data(), px, W), "") << "final disparity";
    ASSERT_EQ(first_difference(oc.data(), ec.data(), px, W), "") << "final confidence";
    if (rep == 0) first_disp = od;
    ASSERT_EQ(first_difference(od.data(), first_disp.data(), px, W), "") << "run-to-run";
  }
  // The map must not be degenerate (the test would then prove little).
  long valid = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) valid += ref_disp.at(x, y) != depthcue::px::kMissing;
  EXPECT_GT(valid, static_cast<long>(px / 3));
  cudaFree(dump);
  cudaFree(dd);
  cudaFree(dc);
}

// Every case with the strips (unless it names a design), the fused and the
// separate WTA with the passes in sequence, then the separate WTA with the passes
// side by side, each with the case's warps a block (the strip width follows from
// them); and with the path lines.
void run_case(const Case& c) {
  if (c.tuning.aggregation != Aggregation::kAuto) {
    run_one(c);
    return;
  }
  for (WtaStage wta : {WtaStage::kFused, WtaStage::kSeparate}) {
    const std::string wn = wta == WtaStage::kFused ? ", fused WTA" : ", separate WTA";
    Case lg = c;
    lg.tuning.aggregation = Aggregation::kStrips;
    lg.tuning.wta = wta;
    lg.tuning.strip = 0;
    lg.tuning.passes = PassOrder::kSequential;
    lg.name += " [strips" + wn + "]";
    run_one(lg);
    if (::testing::Test::HasFatalFailure()) return;
  }
  Case cc = c;
  cc.tuning.aggregation = Aggregation::kStrips;
  cc.tuning.wta = WtaStage::kSeparate;
  cc.tuning.passes = PassOrder::kConcurrent;
  cc.tuning.strip = 0;
  cc.name += " [strips, separate WTA, concurrent passes]";
  run_one(cc);
  if (::testing::Test::HasFatalFailure()) return;
  cc.tuning.passes = PassOrder::kConcurrentWithHorizontal;
  cc.name = c.name + " [strips, separate WTA, concurrent passes with the horizontal paths]";
  run_one(cc);
  if (::testing::Test::HasFatalFailure()) return;
  // The path lines take no launch shape: the case's size and parameters.
  Case pl = c;
  pl.tuning = SweepTuning{};
  pl.tuning.aggregation = Aggregation::kPathLines;
  pl.name = c.name + " [path lines]";
  run_one(pl);
  if (::testing::Test::HasFatalFailure()) return;
  // The same step without Hopper's DPX instructions, and the 8-bit step (where it
  // is exact: 128 padded disparities or more and census length + P2 <= 255; the
  // 16-bit one elsewhere), give the same bits.
  pl.tuning.dpx = false;
  pl.name = c.name + " [path lines, no DPX]";
  run_one(pl);
  if (::testing::Test::HasFatalFailure()) return;
  pl.tuning.dpx = true;
  pl.tuning.byte_step = true;
  pl.name = c.name + " [path lines, 8-bit step]";
  run_one(pl);
}

st::SgmParams params(int n, int dmin, int paths, st::CensusType census = st::CensusType::k9x7) {
  st::SgmParams p;
  p.num_disparities = n;
  p.min_disparity = dmin;
  p.paths = paths;
  p.census = census;
  p.speckle_window = 0;  // the cases that test it turn it on
  return p;
}

TEST(GpuParity, EightPaths64Disparities) {
  REQUIRE_GPU();
  run_case({"97x61 n64 8 paths", 97, 61, params(64, 0, 8)});
}

TEST(GpuParity, FourPathsCentreSymmetricNegativeMinimumMaskedWidth) {
  REQUIRE_GPU();
  Case c{"131x47 n48 dmin -7 4 paths cs", 131, 47, params(48, -7, 4, st::CensusType::kCenterSymmetric9x7)};
  c.far = -3;
  c.near = 9;
  run_case(c);
}

TEST(GpuParity, ManyNarrowStripsAndHandOvers) {
  REQUIRE_GPU();
  // Strips of 2 to 7 lines, one to three warps a strip (so the two hand-over lines
  // fall in one warp, in two, or in a warp that also has inner lines).
  for (int strip : {2, 3, 5, 7}) {
    for (int warps : {1, 2, 3}) {
      Case c{"93x41 strip " + std::to_string(strip) + " warps " + std::to_string(warps), 93, 41, params(64, 2, 8)};
      c.tuning.strip = strip;
      c.tuning.strip_warps = warps;
      run_case(c);
    }
  }
  Case c4{"93x41 4 paths strip 3", 93, 41, params(64, 0, 4)};
  c4.tuning.strip = 3;
  c4.tuning.strip_warps = 2;
  run_case(c4);
  // Taller than wide: strips that start below the first row.
  Case tall{"37x90 strip 4", 37, 90, params(64, 0, 8)};
  tall.tuning.strip = 4;
  tall.tuning.strip_warps = 2;
  run_case(tall);
}

// A line-group case with its passes in sequence, concurrent, and concurrent with
// the horizontal paths beside the strips (the separate WTA).
void run_passes(Case c) {
  const std::string name = c.name;
  for (PassOrder order : {PassOrder::kSequential, PassOrder::kConcurrent, PassOrder::kConcurrentWithHorizontal}) {
    c.tuning.passes = order;
    c.name = name + (order == PassOrder::kSequential   ? ", passes in sequence"
                     : order == PassOrder::kConcurrent ? ", concurrent passes"
                                                       : ", concurrent passes with the horizontal paths");
    run_one(c);
    if (::testing::Test::HasFatalFailure()) return;
  }
}

TEST(GpuParity, LineGroupShapes) {
  REQUIRE_GPU();
  // Blocks of one warp (which reads the hand-over and publishes it), up to the
  // most a block may have, for G = 8, 4 and 2 lines a warp; taller than wide.
  for (int warps : {1, 4, 8}) {
    for (int n : {64, 128, 256}) {
      Case c{"71x45 n" + std::to_string(n) + " line groups, warps " + std::to_string(warps), 71, 45,
             params(n, 0, 8)};
      c.tuning.aggregation = Aggregation::kStrips;
      c.tuning.strip_warps = warps;
      run_passes(c);
      if (HasFatalFailure()) return;
    }
  }
  // Two lines a warp where the default is 8 or 4.
  for (int n : {64, 128}) {
    for (int paths : {4, 8}) {
      for (WtaStage wta : {WtaStage::kFused, WtaStage::kSeparate}) {
        Case c{"83x39 n" + std::to_string(n) + " " + std::to_string(paths) + " paths, 2 lines a warp" +
                   (wta == WtaStage::kFused ? ", fused WTA" : ", separate WTA"),
               83, 39, params(n, 0, paths)};
        c.tuning.aggregation = Aggregation::kStrips;
        c.tuning.lines_per_warp = 2;
        c.tuning.strip_warps = 3;
        c.tuning.wta = wta;
        if (wta == WtaStage::kSeparate) {
          run_passes(c);
        } else {
          run_one(c);
        }
        if (HasFatalFailure()) return;
      }
    }
  }
  Case tall{"29x97 n128 line groups, 3 warps", 29, 97, params(128, 1, 8)};
  tall.tuning.aggregation = Aggregation::kStrips;
  tall.tuning.strip_warps = 3;
  run_passes(tall);
  if (HasFatalFailure()) return;
  Case four{"77x40 n128 4 paths line groups, 2 warps", 77, 40, params(128, 0, 4)};
  four.tuning.aggregation = Aggregation::kStrips;
  four.tuning.strip_warps = 2;
  run_passes(four);
}

TEST(GpuParity, FramesBackToBackOnOneStreamEqualReference) {
  REQUIRE_GPU();
  // As a camera runs it: frames one after the other on the caller's stream with
  // no synchronisation between them, two different pairs in turn, each frame into
  // outputs of its own. A side stream's work not joined before the next frame
  // overwrites what it reads would show as a wrong map.
  const int W = 143, H = 61, kFrames = 6;
  const st::SgmParams p = params(128, 0, 8);
  st::test::SyntheticPair pairs[2] = {st::test::make_pair(W, H, 6, 17, 99u), st::test::make_pair(W, H, 9, 25, 5u)};
  std::vector<float> ref[2];
  DeviceCopy dl[2], dr[2];
  for (int i = 0; i < 2; ++i) {
    const st::StereoImage L = st::StereoImage::from(pairs[i].left.view());
    const st::StereoImage R = st::StereoImage::from(pairs[i].right.view());
    ImageF disp, conf;
    ASSERT_TRUE(st::ref::compute(L, R, p, &disp, &conf, nullptr).is_ok());
    ref[i].resize(static_cast<std::size_t>(W) * H);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) ref[i][static_cast<std::size_t>(y) * W + x] = disp.at(x, y);
    upload(L, &dl[i]);
    upload(R, &dr[i]);
  }
  ASSERT_NE(first_difference(ref[0].data(), ref[1].data(), ref[0].size(), W), "")
      << "the two pairs must give different maps";
  cudaStream_t stream = nullptr;
  CUDA_OK(cudaStreamCreateWithFlags(&stream, cudaStreamNonBlocking));
  // The three pass orders of the strips, then the path lines (order -1).
  for (int which : {0, 1, 2, -1}) {
    const PassOrder order = which == 0   ? PassOrder::kSequential
                            : which == 1 ? PassOrder::kConcurrent
                                         : PassOrder::kConcurrentWithHorizontal;
    SCOPED_TRACE(which < 0 ? std::string("path lines") : "pass order " + std::to_string(static_cast<int>(order)));
    SweepTuning t;
    if (which < 0) {
      t.aggregation = Aggregation::kPathLines;
    } else {
      t.aggregation = Aggregation::kStrips;
      t.wta = WtaStage::kSeparate;
      t.passes = order;
    }
    GpuSgm sgm;
    ASSERT_TRUE(sgm.initialize(p, W, H, t).is_ok());
    std::vector<float*> out(kFrames, nullptr);
    for (auto& o : out) {
      CUDA_OK(cudaMalloc(reinterpret_cast<void**>(&o), static_cast<std::size_t>(W) * H * sizeof(float)));
      CUDA_OK(cudaMemset(o, 0x7F, static_cast<std::size_t>(W) * H * sizeof(float)));
    }
    for (int f = 0; f < kFrames; ++f) {
      const int i = f & 1;
      const Status s = sgm.run({dl[i].ptr, dl[i].pitch, W, H, st::PixelType::kGrey8},
                               {dr[i].ptr, dr[i].pitch, W, H, st::PixelType::kGrey8}, out[f], W * sizeof(float),
                               nullptr, 0, stream);
      ASSERT_TRUE(s.is_ok()) << s.to_string();
    }
    CUDA_OK(cudaStreamSynchronize(stream));
    for (int f = 0; f < kFrames; ++f) {
      SCOPED_TRACE("frame " + std::to_string(f));
      std::vector<float> got(static_cast<std::size_t>(W) * H);
      CUDA_OK(cudaMemcpy(got.data(), out[f], got.size() * sizeof(float), cudaMemcpyDeviceToHost));
      EXPECT_EQ(first_difference(got.data(), ref[f & 1].data(), got.size(), W), "");
    }
    for (auto& o : out) cudaFree(o);
  }
  cudaStreamDestroy(stream);
}

TEST(GpuParity, SeparateWtaOverwritingTheForwardSumEqualsReference) {
  REQUIRE_GPU();
  // Without a sum dump the separate WTA's backward pass writes S over S_f (what
  // production runs); run_one always dumps, so compare the final maps here.
  const int W = 119, H = 57;
  auto pair = st::test::make_pair(W, H, 6, 17, 4321u);
  const st::StereoImage L = st::StereoImage::from(pair.left.view()), R = st::StereoImage::from(pair.right.view());
  for (int paths : {4, 8}) {
    const st::SgmParams p = params(128, 1, paths);
    ImageF ref_disp, ref_conf;
    ASSERT_TRUE(st::ref::compute(L, R, p, &ref_disp, &ref_conf, nullptr).is_ok());
    DeviceCopy dl, dr;
    upload(L, &dl);
    upload(R, &dr);
    for (int variant = 1; variant < 5; ++variant) {
      SCOPED_TRACE(std::to_string(paths) + " paths, " +
                   (variant == 1   ? "strips"
                    : variant == 2 ? "strips, concurrent passes"
                    : variant == 3 ? "strips, concurrent passes with the horizontal paths"
                                   : "path lines"));
      SweepTuning t;
      if (variant == 4) {
        t.aggregation = Aggregation::kPathLines;
      } else {
        t.aggregation = Aggregation::kStrips;
        t.wta = WtaStage::kSeparate;
        t.passes = variant == 1   ? PassOrder::kSequential
                   : variant == 2 ? PassOrder::kConcurrent
                                  : PassOrder::kConcurrentWithHorizontal;
      }
      GpuSgm sgm;
      ASSERT_TRUE(sgm.initialize(p, W, H, t).is_ok());
      float *dd = nullptr, *dc = nullptr;
      CUDA_OK(cudaMalloc(reinterpret_cast<void**>(&dd), W * H * sizeof(float)));
      CUDA_OK(cudaMalloc(reinterpret_cast<void**>(&dc), W * H * sizeof(float)));
      for (int rep = 0; rep < 2; ++rep) {
        ASSERT_TRUE(sgm.run({dl.ptr, dl.pitch, W, H, st::PixelType::kGrey8},
                            {dr.ptr, dr.pitch, W, H, st::PixelType::kGrey8}, dd, W * sizeof(float), dc,
                            W * sizeof(float), nullptr)
                        .is_ok());
        CUDA_OK(cudaDeviceSynchronize());
        const auto od = download(dd, static_cast<std::size_t>(W) * H), oc = download(dc, static_cast<std::size_t>(W) * H);
        for (int y = 0; y < H; ++y)
          for (int x = 0; x < W; ++x) {
            ASSERT_EQ(od[static_cast<std::size_t>(y) * W + x], ref_disp.at(x, y)) << x << "," << y << " run " << rep;
            ASSERT_EQ(oc[static_cast<std::size_t>(y) * W + x], ref_conf.at(x, y)) << x << "," << y << " run " << rep;
          }
      }
      cudaFree(dd);
      cudaFree(dc);
    }
  }
}

TEST(GpuParity, TwoInstancesOfDifferentSharedMemoryNeeds) {
  REQUIRE_GPU();
  // The shared-memory limit is the kernel's, shared by instances: a smaller
  // instance initialized later must not break a larger one's launches.
  auto pair = st::test::make_pair(300, 40, 6, 17, 77u);
  const st::StereoImage L = st::StereoImage::from(pair.left.view()), R = st::StereoImage::from(pair.right.view());
  DeviceCopy dl, dr;
  upload(L, &dl);
  upload(R, &dr);
  SweepTuning big;
  big.aggregation = Aggregation::kStrips;
  big.strip_warps = 8;
  SweepTuning small = big;
  small.strip_warps = 1;
  GpuSgm a, b;
  ASSERT_TRUE(a.initialize(params(512, 0, 8), 300, 40, big).is_ok());
  ASSERT_TRUE(b.initialize(params(512, 0, 8), 300, 40, small).is_ok());
  float* dd = nullptr;
  CUDA_OK(cudaMalloc(reinterpret_cast<void**>(&dd), 300 * 40 * sizeof(float)));
  const Status s = a.run({dl.ptr, dl.pitch, 300, 40, st::PixelType::kGrey8},
                         {dr.ptr, dr.pitch, 300, 40, st::PixelType::kGrey8}, dd, 300 * sizeof(float), nullptr, 0,
                         nullptr);
  EXPECT_TRUE(s.is_ok()) << s.to_string();
  CUDA_OK(cudaDeviceSynchronize());
  cudaFree(dd);
}

TEST(GpuParity, LineGroupTuningErrorsNameTheField) {
  REQUIRE_GPU();
  GpuSgm sgm;
  SweepTuning t;
  t.aggregation = Aggregation::kStrips;
  t.strip_warps = 2;
  t.strip = 5;  // 128 disparities: 4 lines a warp, so only 8 (or 0) fits
  Status s = sgm.initialize(params(128, 0, 8), 64, 32, t);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.to_string().find("tuning.strip = 5"), std::string::npos) << s.to_string();
  t.strip = 8;
  s = sgm.initialize(params(128, 0, 8), 64, 32, t);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(sgm.tuning().aggregation, Aggregation::kStrips);
  EXPECT_EQ(sgm.tuning().strip, 8);
  t.lines_per_warp = 3;
  s = sgm.initialize(params(128, 0, 8), 64, 32, t);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.to_string().find("tuning.lines_per_warp = 3"), std::string::npos) << s.to_string();
  t.lines_per_warp = 0;
  t.strip = 0;
  t.strip_warps = 9;
  s = sgm.initialize(params(128, 0, 8), 64, 32, t);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.to_string().find("tuning.strip_warps = 9"), std::string::npos) << s.to_string();
  // A strip width alone sets the warps.
  t.strip_warps = 0;
  t.strip = 12;
  s = sgm.initialize(params(128, 0, 8), 64, 32, t);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(sgm.tuning().strip_warps, 3);
  t.strip = 0;
  // Concurrent passes need the separate WTA, and name the field.
  // A refused tuning names the field and leaves the last good one in place.
  auto refused = [&](const SweepTuning& bad, const std::string& text) {
    const SweepTuning before = sgm.tuning();
    const Status r = sgm.initialize(params(128, 0, 8), 64, 32, bad);
    EXPECT_EQ(r.code(), StatusCode::kInvalidArgument) << text;
    EXPECT_NE(r.to_string().find(text), std::string::npos) << r.to_string();
    EXPECT_EQ(sgm.tuning().passes, before.passes) << text;
    EXPECT_EQ(sgm.tuning().aggregation, before.aggregation) << text;
    EXPECT_EQ(sgm.tuning().strip_warps, before.strip_warps) << text;
  };
  t.aggregation = Aggregation::kStrips;
  t.passes = static_cast<PassOrder>(5);
  refused(t, "tuning.passes = 5");
  t.passes = PassOrder::kConcurrent;
  t.wta = WtaStage::kFused;
  refused(t, "tuning.passes = kConcurrent needs tuning.wta");
  t.passes = PassOrder::kConcurrentWithHorizontal;
  t.wta = WtaStage::kFused;
  refused(t, "tuning.passes = kConcurrentWithHorizontal needs tuning.wta");
  t.wta = WtaStage::kAuto;
  t.passes = PassOrder::kConcurrent;
  t.aggregation = Aggregation::kAuto;
  s = sgm.initialize(params(128, 0, 8), 64, 32, t);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(sgm.tuning().passes, PassOrder::kConcurrent);
  EXPECT_EQ(sgm.tuning().wta, WtaStage::kSeparate);
  EXPECT_EQ(sgm.tuning().aggregation, Aggregation::kStrips) << "a strip field given selects the strips";
  // Automatic: a resolved aggregation and, for the strips, WTA stage and pass
  // order, never kAuto.
  ASSERT_TRUE(sgm.initialize(params(128, 0, 8), 64, 32).is_ok());
  EXPECT_NE(sgm.tuning().aggregation, Aggregation::kAuto);
  if (sgm.tuning().aggregation == Aggregation::kStrips) {
    EXPECT_NE(sgm.tuning().wta, WtaStage::kAuto);
    EXPECT_NE(sgm.tuning().passes, PassOrder::kAuto);
  }
  // A strip setting given selects the strips.
  SweepTuning strip_given;
  strip_given.strip_warps = 2;
  ASSERT_TRUE(sgm.initialize(params(128, 0, 8), 64, 32, strip_given).is_ok());
  EXPECT_EQ(sgm.tuning().aggregation, Aggregation::kStrips);
}

TEST(GpuParity, PathLineTuningErrorsNameTheField) {
  REQUIRE_GPU();
  GpuSgm sgm;
  SweepTuning t;
  t.aggregation = Aggregation::kPathLines;
  ASSERT_TRUE(sgm.initialize(params(128, 0, 8), 64, 32, t).is_ok());
  EXPECT_EQ(sgm.tuning().aggregation, Aggregation::kPathLines);
  EXPECT_EQ(sgm.tuning().wta, WtaStage::kSeparate);
  auto refused = [&](SweepTuning bad, const std::string& field) {
    const Status r = sgm.initialize(params(128, 0, 8), 64, 32, bad);
    EXPECT_EQ(r.code(), StatusCode::kInvalidArgument) << field;
    EXPECT_NE(r.to_string().find(field + " is a strip-pass setting"), std::string::npos) << r.to_string();
    EXPECT_EQ(sgm.tuning().aggregation, Aggregation::kPathLines) << "a refusal keeps the previous tuning";
  };
  SweepTuning b = t;
  b.wta = WtaStage::kFused;
  refused(b, "tuning.wta");
  b = t;
  b.passes = PassOrder::kConcurrent;
  refused(b, "tuning.passes");
  b = t;
  b.strip = 4;
  refused(b, "tuning.strip");
  b = t;
  b.strip_warps = 2;
  refused(b, "tuning.strip_warps");
  b = t;
  b.lines_per_warp = 2;
  refused(b, "tuning.lines_per_warp");
  b = t;
  b.dpx = false;
  EXPECT_TRUE(sgm.initialize(params(128, 0, 8), 64, 32, b).is_ok()) << "the path lines take dpx = false";
  EXPECT_FALSE(sgm.tuning().dpx);
  SweepTuning strips_no_dpx;
  strips_no_dpx.aggregation = Aggregation::kStrips;
  strips_no_dpx.dpx = false;
  const Status sd = sgm.initialize(params(128, 0, 8), 64, 32, strips_no_dpx);
  EXPECT_EQ(sd.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(sd.to_string().find("tuning.dpx = false is a path-line setting"), std::string::npos) << sd.to_string();
  b = t;
  b.byte_step = true;
  EXPECT_TRUE(sgm.initialize(params(128, 0, 8), 64, 32, b).is_ok()) << "the path lines take byte_step = true";
  EXPECT_TRUE(sgm.tuning().byte_step);
  SweepTuning strips_8;
  strips_8.aggregation = Aggregation::kStrips;
  strips_8.byte_step = true;
  const Status s8 = sgm.initialize(params(128, 0, 8), 64, 32, strips_8);
  EXPECT_EQ(s8.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s8.to_string().find("tuning.byte_step = true is a path-line setting"), std::string::npos)
      << s8.to_string();
  b = t;
  b.aggregation = static_cast<Aggregation>(9);
  const Status r = sgm.initialize(params(128, 0, 8), 64, 32, b);
  EXPECT_EQ(r.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.to_string().find("tuning.aggregation = 9"), std::string::npos) << r.to_string();
}

TEST(GpuParity, SixteenBitHorizontalPaths) {
  REQUIRE_GPU();
  // P2 + 62 >= 256: the horizontal paths' volumes hold 16-bit values.
  st::SgmParams p = params(64, 0, 8);
  p.p1 = 20;
  p.p2 = 900;
  run_case({"89x37 p2 900", 89, 37, p});
  p.adaptive_p2 = true;
  p.paths = 4;
  run_case({"89x37 p2 900 adaptive 4 paths", 89, 37, p});
}

TEST(GpuParity, SetParamsThatOutgrowEightBitPathsAreRefused) {
  REQUIRE_GPU();
  GpuSgm sgm;
  st::SgmParams p = params(64, 0, 8);
  ASSERT_TRUE(sgm.initialize(p, 64, 32).is_ok());
  p.p2 = 250;
  const Status s = sgm.set_params(p);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s.to_string();
  EXPECT_NE(s.to_string().find("p2 = 250"), std::string::npos) << s.to_string();
  p.p2 = 150;
  EXPECT_TRUE(sgm.set_params(p).is_ok());
}

TEST(GpuParity, AdaptiveP2UniquenessNoSubpixel128) {
  REQUIRE_GPU();
  st::SgmParams p = params(128, 3, 8);
  p.adaptive_p2 = true;
  p.adaptive_p2_scale = 9;
  p.uniqueness_ratio = 15;
  p.subpixel = false;
  p.p1 = 7;
  p.p2 = 90;
  run_case({"257x93 n128 adaptive", 257, 93, p});
  p.speckle_window = 60;
  p.speckle_range = 1;
  run_case({"257x93 n128 adaptive speckle", 257, 93, p});
  p.speckle_window = 0;
  p.lr_check = false;
  p.median = false;
  run_case({"257x93 n128 no LR no median", 257, 93, p});
}

TEST(GpuParity, SixteenBitAndRgbInput) {
  REQUIRE_GPU();
  st::SgmParams p = params(64, 0, 8);
  p.adaptive_p2 = true;
  p.speckle_window = 20;
  run_case({"101x53 grey16", 101, 53, p, st::PixelType::kGrey16});
  run_case({"101x53 rgb8", 101, 53, p, st::PixelType::kRgb8});
}

TEST(GpuParity, Wide256And512Disparities) {
  REQUIRE_GPU();
  run_case({"300x40 n256", 300, 40, params(256, 0, 8)});
  run_case({"300x40 n200 masked", 300, 40, params(200, -20, 8)});
  run_case({"600x21 n512", 600, 21, params(512, 0, 8)});
  run_case({"600x21 n400 4 paths", 600, 21, params(400, 0, 4)});
}

TEST(GpuParity, LargeOddFrame) {
  REQUIRE_GPU();
  st::SgmParams p = params(128, 0, 8);
  p.speckle_window = 200;
  p.adaptive_p2 = true;
  Case c{"631x479 n128 speckle 200", 631, 479, p};
  c.far = 20;
  c.near = 60;
  run_case(c);
}

TEST(GpuParity, BackendThroughTheInterfaceEqualsReference) {
  REQUIRE_GPU();
  auto pair = st::test::make_pair(173, 67, 4, 13, 99);
  st::SgmParams p = params(64, 0, 8);
  Status s;
  auto gpu = st::make_stereo_matcher("cuda", p, &s);
  ASSERT_TRUE(gpu) << s.to_string();
  auto cpu = st::make_stereo_matcher("reference", p, &s);
  ASSERT_TRUE(cpu);
  ImageF a, b, ca, cb;
  st::MatchTimings t;
  ASSERT_TRUE(gpu->compute(st::StereoImage::from(pair.left.view()), st::StereoImage::from(pair.right.view()), &a, &ca, &t)
                  .is_ok());
  EXPECT_GT(t.device_ms, 0.0);
  ASSERT_TRUE(cpu->compute(st::StereoImage::from(pair.left.view()), st::StereoImage::from(pair.right.view()), &b, &cb)
                  .is_ok());
  for (int y = 0; y < 67; ++y)
    for (int x = 0; x < 173; ++x) {
      ASSERT_EQ(a.at(x, y), b.at(x, y)) << x << "," << y;
      ASSERT_EQ(ca.at(x, y), cb.at(x, y)) << x << "," << y;
    }
  // A second, differently sized frame through the same object.
  auto pair2 = st::test::make_pair(88, 45, 3, 9, 98);
  ASSERT_TRUE(gpu->compute(st::StereoImage::from(pair2.left.view()), st::StereoImage::from(pair2.right.view()), &a)
                  .is_ok());
  ASSERT_TRUE(cpu->compute(st::StereoImage::from(pair2.left.view()), st::StereoImage::from(pair2.right.view()), &b)
                  .is_ok());
  for (int y = 0; y < 45; ++y)
    for (int x = 0; x < 88; ++x) ASSERT_EQ(a.at(x, y), b.at(x, y)) << x << "," << y;
}

TEST(GpuParity, RemapEqualsTheReferenceRemap) {
  REQUIRE_GPU();
  const int W = 211, H = 77;
  std::mt19937 rng(5);
  ImageU8 rgb(W, H, 3), grey(W, H, 1);
  Image<std::uint16_t> g16(W, H, 1);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      for (int c = 0; c < 3; ++c) rgb.at(x, y, c) = static_cast<std::uint8_t>(rng());
      grey.at(x, y) = static_cast<std::uint8_t>(rng());
      g16.at(x, y) = static_cast<std::uint16_t>(rng());
    }
  ImageF mx(W, H), my(W, H);
  std::uniform_real_distribution<float> jitter(-3.0f, 3.0f);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      mx.at(x, y) = x * 0.97f + 2.0f + jitter(rng);
      my.at(x, y) = y * 1.02f - 1.0f + jitter(rng);
    }
  float *dmx = nullptr, *dmy = nullptr;
  std::size_t mp = 0;
  CUDA_OK(cudaMallocPitch(reinterpret_cast<void**>(&dmx), &mp, W * sizeof(float), H));
  CUDA_OK(cudaMallocPitch(reinterpret_cast<void**>(&dmy), &mp, W * sizeof(float), H));
  CUDA_OK(cudaMemcpy2D(dmx, mp, mx.data(), mx.stride() * 4, W * 4, H, cudaMemcpyHostToDevice));
  CUDA_OK(cudaMemcpy2D(dmy, mp, my.data(), my.stride() * 4, W * 4, H, cudaMemcpyHostToDevice));
  for (const st::StereoImage& in :
       {st::StereoImage::from(rgb.view()), st::StereoImage::from(grey.view()), st::StereoImage::from(g16.view())}) {
    SCOPED_TRACE(st::to_string(in.type));
    DeviceCopy d;
    upload(in, &d);
    const std::size_t row = static_cast<std::size_t>(W) * st::bytes_per_pixel(in.type);
    void* out = nullptr;
    std::size_t op = 0;
    CUDA_OK(cudaMallocPitch(&out, &op, row, H));
    ASSERT_TRUE(remap_bilinear({d.ptr, d.pitch, W, H, in.type}, dmx, dmy, mp, out, op, W, H, nullptr).is_ok());
    std::vector<std::uint8_t> got(row * H);
    CUDA_OK(cudaMemcpy2D(got.data(), row, out, op, row, H, cudaMemcpyDeviceToHost));
    cudaFree(out);
    st::StereoBuffer want;
    ASSERT_TRUE(st::remap_reference(in, mx, my, &want).is_ok());
    const st::StereoImage wv = want.view();
    std::vector<std::uint8_t> exp(row * H);
    for (int y = 0; y < H; ++y) std::memcpy(exp.data() + row * y, wv.row(y), row);
    ASSERT_EQ(first_difference(got.data(), exp.data(), row * H, static_cast<int>(row)), "");
  }
  cudaFree(dmx);
  cudaFree(dmy);
}

}  // namespace
}  // namespace depthcue::cuda::stereo
