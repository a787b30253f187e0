// GPU (label gpu): SmPartition, the green-context SM partitions of
// depthcue-bench --sms. Partitions of 8 and 16 SMs: current_sm_count() reports the
// partition inside and the device after; the runtime API works inside (device
// memory, a stream created inside, the legacy default stream); the kernels of a
// stream created inside run on no more SMs than the partition has (and outside on
// more); our SGM gives the same disparity map inside as outside. Without a GPU
// these skip, except the argument checks and current_sm_count()'s 0, which need
// none; where the driver refuses green contexts (kUnavailable: a property of the
// machine) they skip with the driver's refusal.
#include <gtest/gtest.h>

#include <cuda_runtime_api.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "depthcue/cuda/stereo/gpu_sgm.h"
#include "depthcue/cuda/stereo/sm_partition.h"
#include "sm_probe.h"
#include "stereo_test_util.h"

namespace depthcue::cuda::stereo {
namespace {

namespace st = depthcue::stereo;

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

int device_sms() {
  int dev = 0, sms = 0;
  EXPECT_EQ(cudaGetDevice(&dev), cudaSuccess);
  EXPECT_EQ(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, dev), cudaSuccess);
  return sms;
}

// Creates a partition of `n` SMs into *p. Sets *refused (and the caller skips)
// where the driver refuses green contexts; any other failure fails the test.
void create_or_refused(int n, SmPartition* p, std::string* refused) {
  const Status s = SmPartition::create(n, p);
  if (s.code() == StatusCode::kUnavailable) {
    *refused = s.to_string();
    return;
  }
  ASSERT_TRUE(s.is_ok()) << s.to_string();
}

#define CREATE_OR_SKIP(n, p)                                              \
  do {                                                                    \
    std::string refused_;                                                 \
    create_or_refused((n), (p), &refused_);                               \
    if (::testing::Test::HasFatalFailure()) return;                       \
    if (!refused_.empty()) GTEST_SKIP() << "the driver refuses: " << refused_; \
  } while (0)

TEST(SmPartition, RefusesCountsBelowOneNamingSmCount) {
  // Checked before the device: holds on any machine.
  for (int n : {0, -1, -100}) {
    SmPartition p;
    const Status s = SmPartition::create(n, &p);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.to_string();
    EXPECT_NE(s.message().find("sm_count"), std::string::npos) << s.message();
    EXPECT_FALSE(p.active());
  }
  EXPECT_EQ(SmPartition::create(8, nullptr).code(), StatusCode::kInvalidArgument);
}

TEST(SmPartition, CurrentSmCountIsZeroWithoutDeviceElseTheDevicesCount) {
  if (!have_gpu()) {
    EXPECT_EQ(current_sm_count(), 0);
    SmPartition p;
    EXPECT_EQ(SmPartition::create(8, &p).code(), StatusCode::kUnavailable);
    return;
  }
  EXPECT_EQ(current_sm_count(), device_sms());
}

TEST(SmPartition, RefusesMoreThanTheDevicesSmsNamingSmCount) {
  REQUIRE_GPU();
  SmPartition p;
  const Status s = SmPartition::create(device_sms() + 1, &p);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.to_string();
  EXPECT_NE(s.message().find("sm_count"), std::string::npos) << s.message();
  EXPECT_FALSE(p.active());
  EXPECT_EQ(current_sm_count(), device_sms());
}

class SmPartitionOf : public ::testing::TestWithParam<int> {};

TEST_P(SmPartitionOf, ReportsItsCountInsideAndTheDevicesAfter) {
  REQUIRE_GPU();
  const int n = GetParam(), whole = device_sms();
  if (n > whole) GTEST_SKIP() << "the device has only " << whole << " SMs";
  ASSERT_EQ(current_sm_count(), whole);
  {
    SmPartition p;
    CREATE_OR_SKIP(n, &p);
    EXPECT_TRUE(p.active());
    EXPECT_GE(p.sm_count(), n);  // rounded up to the device's granularity, never down
    EXPECT_LE(p.sm_count(), whole);
    EXPECT_EQ(p.requested_sm_count(), n);
    EXPECT_EQ(p.device_sm_count(), whole);
    EXPECT_EQ(current_sm_count(), p.sm_count());

    // The runtime inside: memory, a stream created inside, and the legacy default stream.
    constexpr std::size_t kBytes = std::size_t{1} << 20;
    cudaStream_t stream = nullptr;
    CUDA_OK(cudaStreamCreateWithFlags(&stream, cudaStreamNonBlocking));
    void* buf = nullptr;
    CUDA_OK(cudaMalloc(&buf, kBytes));
    std::vector<std::uint8_t> host(kBytes, 0);
    CUDA_OK(cudaMemsetAsync(buf, 0x5A, kBytes, stream));
    CUDA_OK(cudaMemcpyAsync(host.data(), buf, kBytes, cudaMemcpyDeviceToHost, stream));
    CUDA_OK(cudaStreamSynchronize(stream));
    EXPECT_EQ(std::vector<std::uint8_t>(kBytes, 0x5A), host) << "memset on a stream created inside";
    CUDA_OK(cudaMemset(buf, 0x33, kBytes));  // stream 0
    CUDA_OK(cudaMemcpy(host.data(), buf, kBytes, cudaMemcpyDeviceToHost));
    EXPECT_EQ(std::vector<std::uint8_t>(kBytes, 0x33), host) << "memset on the legacy default stream";
    CUDA_OK(cudaFree(buf));
    CUDA_OK(cudaStreamDestroy(stream));
    EXPECT_EQ(current_sm_count(), p.sm_count());
  }
  EXPECT_EQ(current_sm_count(), whole);
  // A second partition after the first is gone, and an early reset().
  SmPartition q;
  CREATE_OR_SKIP(n, &q);
  EXPECT_EQ(current_sm_count(), q.sm_count());
  q.reset();
  EXPECT_FALSE(q.active());
  EXPECT_EQ(current_sm_count(), whole);
}

TEST_P(SmPartitionOf, KernelsOfAStreamCreatedInsideStayOnItsSms) {
  REQUIRE_GPU();
  const int n = GetParam(), whole = device_sms();
  if (n > whole) GTEST_SKIP() << "the device has only " << whole << " SMs";
  cudaStream_t outside = nullptr;
  CUDA_OK(cudaStreamCreateWithFlags(&outside, cudaStreamNonBlocking));
  int used_outside = 0;
  CUDA_OK(test::count_sms_used(outside, &used_outside));
  int used_inside = 0, partition_sms = 0;
  {
    SmPartition p;
    CREATE_OR_SKIP(n, &p);
    partition_sms = p.sm_count();
    cudaStream_t inside = nullptr;
    CUDA_OK(cudaStreamCreateWithFlags(&inside, cudaStreamNonBlocking));
    CUDA_OK(test::count_sms_used(inside, &used_inside));
    CUDA_OK(cudaStreamDestroy(inside));
  }
  CUDA_OK(cudaStreamDestroy(outside));
  // The driver documents more SMs than provisioned only under MPS with an active
  // thread percentage and with dynamic-parallelism modules, neither of which is here.
  EXPECT_GE(used_inside, 1);
  EXPECT_LE(used_inside, partition_sms) << "the partition's kernels ran on " << used_inside << " SMs";
  if (partition_sms < whole) {
    EXPECT_GT(used_outside, partition_sms) << "outside, the same launch ran on " << used_outside << " of " << whole;
  }
}

// One SGM frame of `pair` on a stream created here (so inside a partition, if
// one is current); the disparity map, dense.
void run_sgm(const st::test::SyntheticPair& pair, const SgmParams& params, const SweepTuning& tuning,
             std::vector<float>* disp) {
  const int w = pair.left.width(), h = pair.left.height();
  cudaStream_t stream = nullptr;
  CUDA_OK(cudaStreamCreateWithFlags(&stream, cudaStreamNonBlocking));
  void* img[2] = {nullptr, nullptr};
  std::size_t pitch = 0, dpitch = 0;
  for (int v = 0; v < 2; ++v) {
    const auto& im = v == 0 ? pair.left : pair.right;
    CUDA_OK(cudaMallocPitch(&img[v], &pitch, w, h));
    CUDA_OK(cudaMemcpy2DAsync(img[v], pitch, im.data(), static_cast<std::size_t>(im.stride()), w, h,
                              cudaMemcpyHostToDevice, stream));
  }
  float* dd = nullptr;
  CUDA_OK(cudaMallocPitch(reinterpret_cast<void**>(&dd), &dpitch, w * sizeof(float), h));
  {
    GpuSgm sgm;  // its side streams (concurrent passes) are created here too
    const Status init = sgm.initialize(params, w, h, tuning);
    ASSERT_TRUE(init.is_ok()) << init.to_string();
    const DeviceImage L{img[0], pitch, w, h, st::PixelType::kGrey8}, R{img[1], pitch, w, h, st::PixelType::kGrey8};
    const Status run = sgm.run(L, R, dd, dpitch, nullptr, 0, stream);
    ASSERT_TRUE(run.is_ok()) << run.to_string();
    disp->assign(static_cast<std::size_t>(w) * h, 0.f);
    CUDA_OK(cudaMemcpy2DAsync(disp->data(), w * sizeof(float), dd, dpitch, w * sizeof(float), h,
                              cudaMemcpyDeviceToHost, stream));
    CUDA_OK(cudaStreamSynchronize(stream));
  }
  CUDA_OK(cudaFree(dd));
  CUDA_OK(cudaFree(img[0]));
  CUDA_OK(cudaFree(img[1]));
  CUDA_OK(cudaStreamDestroy(stream));
}

TEST_P(SmPartitionOf, SgmInsideGivesTheSameDisparitiesAsOutside) {
  REQUIRE_GPU();
  const int n = GetParam();
  if (n > device_sms()) GTEST_SKIP() << "the device has only " << device_sms() << " SMs";
  const auto pair = st::test::make_pair(200, 120, 6, 17, 4242u);
  SgmParams params;
  params.num_disparities = 64;
  // The library's own choices, and the three-stream pass order (side streams).
  SweepTuning three_streams;
  three_streams.aggregation = Aggregation::kStrips;
  three_streams.wta = WtaStage::kSeparate;
  three_streams.passes = PassOrder::kConcurrentWithHorizontal;
  for (const SweepTuning& tuning : {SweepTuning{}, three_streams}) {
    SCOPED_TRACE(tuning.passes == PassOrder::kAuto ? "automatic tuning" : "concurrent passes and horizontal paths");
    std::vector<float> outside, inside;
    run_sgm(pair, params, tuning, &outside);
    if (::testing::Test::HasFatalFailure()) return;
    {
      SmPartition p;
      CREATE_OR_SKIP(n, &p);
      run_sgm(pair, params, tuning, &inside);
      if (::testing::Test::HasFatalFailure()) return;
    }
    ASSERT_EQ(outside.size(), inside.size());
    EXPECT_EQ(std::memcmp(outside.data(), inside.data(), outside.size() * sizeof(float)), 0)
        << st::test::first_difference(outside.data(), inside.data(), outside.size(), pair.left.width());
    // Not a map of rejections only: the pair has texture everywhere.
    std::size_t valid = 0;
    for (float d : outside) valid += d >= 0;
    EXPECT_GT(valid, outside.size() / 2);
  }
}

INSTANTIATE_TEST_SUITE_P(Sms, SmPartitionOf, ::testing::Values(8, 16),
                         [](const ::testing::TestParamInfo<int>& i) { return std::to_string(i.param); });

}  // namespace
}  // namespace depthcue::cuda::stereo
