// The host side of the end-to-end VM test (vm_depthcued_e2e.sh): talks to depthcued
// through the host SDK (depthcue::host::Device), like an integrator's program.
//   depthcue_v4l2_e2e_client URI raw WxH          raw left frame == the fed grey cones view (crop), as RGB
//   depthcue_v4l2_e2e_client URI enhanced WxH     an enhanced frame of the fed size arrives
//   depthcue_v4l2_e2e_client URI wait lost|connected SECONDS
// Exit 0 on success; 1 with one line saying what was wrong.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "depthcue/host/device.h"
#include "vm_test_util.h"

using namespace depthcue;
namespace tu = depthcue::capture::v4l2::testing;

namespace {
constexpr int kFullW = DEPTHCUE_VM_FRAME_WIDTH, kFullH = DEPTHCUE_VM_FRAME_HEIGHT;
int kW = kFullW, kH = kFullH;  // the fed size (argument WxH)

int fail(const std::string& what) {
  std::printf("client: FAILED: %s\n", what.c_str());
  return 1;
}

int snapshot(host::Device& dev, protocol::StreamKind kind, bool check_content) {
  host::Frame f;
  Status s = dev.snapshot(kind, protocol::Codec::kRaw, &f, std::chrono::milliseconds(120000));
  if (!s.is_ok()) return fail("snapshot: " + s.to_string());
  ImageU8 rgb;
  s = f.to_rgb(&rgb);
  if (!s.is_ok()) return fail("to_rgb: " + s.to_string());
  if (rgb.width() != kW || rgb.height() != kH)
    return fail("frame is " + std::to_string(rgb.width()) + "x" + std::to_string(rgb.height()) + ", fed " +
                std::to_string(kW) + "x" + std::to_string(kH));
  long long differ = 0;
  if (check_content) {
    const std::vector<std::uint8_t> grey = tu::to_grey(tu::crop(tu::load_rgb("cones", "im2", kFullW, kFullH), kW, kH));
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x)
        for (int c = 0; c < 3; ++c) differ += rgb.at(x, y, c) != grey[static_cast<std::size_t>(y) * kW + x];
    if (differ != 0)
      return fail(std::to_string(differ) + " of " + std::to_string(kW * kH * 3) +
                  " samples of the raw frame differ from the fed left view");
  } else {
    // The enhanced picture is the fed view, processed: not blank, and still the scene.
    bool varied = false;
    for (int y = 0; y < kH && !varied; ++y)
      for (int x = 0; x < kW && !varied; ++x) varied = rgb.at(x, y, 0) != rgb.at(0, 0, 0);
    if (!varied) return fail("the enhanced frame is uniform");
  }
  std::printf("client: %s frame %llu, %dx%d, capture -> here %.0f ms%s\n", kind == protocol::StreamKind::kRawLeft ? "raw" : "enhanced",
              static_cast<unsigned long long>(f.meta.capture_sequence), rgb.width(), rgb.height(), f.end_to_end_ms(),
              check_content ? ", bit-exact" : "");
  return 0;
}

int wait_camera(host::Device& dev, bool want_connected, double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  protocol::Statistics st;
  do {
    Status s = dev.get_statistics(&st);
    if (s.is_ok() && st.camera_connected == want_connected) {
      std::printf("client: camera %s (captured %llu frames)\n", want_connected ? "connected" : "lost",
                  static_cast<unsigned long long>(st.frames_captured));
      return 0;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  } while (std::chrono::steady_clock::now() < until);
  return fail(std::string("the camera was not reported ") + (want_connected ? "connected" : "lost") + " within " +
              std::to_string(seconds) + " s");
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s URI raw|enhanced WxH | URI wait lost|connected SECONDS\n", argv[0]);
    return 2;
  }
  host::ConnectOptions o;
  o.client_name = "v4l2-e2e";
  o.request_timeout = std::chrono::milliseconds(30000);
  o.connect_timeout = std::chrono::milliseconds(10000);
  Status s;
  auto dev = host::Device::connect(argv[1], o, &s);
  if (!dev) return fail("connect " + std::string(argv[1]) + ": " + s.to_string());
  const std::string cmd = argv[2];
  if ((cmd == "raw" || cmd == "enhanced") && argc == 4) {
    if (std::sscanf(argv[3], "%dx%d", &kW, &kH) != 2 || kW > kFullW || kH > kFullH)
      return fail(std::string("bad size ") + argv[3]);
    return snapshot(*dev, cmd == "raw" ? protocol::StreamKind::kRawLeft : protocol::StreamKind::kEnhanced, cmd == "raw");
  }
  if (cmd == "wait" && argc == 5) return wait_camera(*dev, std::string(argv[3]) == "connected", std::atof(argv[4]));
  std::fprintf(stderr, "%s: unknown command\n", argv[0]);
  return 2;
}
