// The host side of the end-to-end VM test (vm_depthcued_e2e.sh): talks to depthcued
// through the host SDK (depthcue::host::Device), like an integrator's program.
//   depthcue_v4l2_e2e_client URI raw WxH          raw left frame == the fed grey cones view (crop), as RGB
//   depthcue_v4l2_e2e_client URI enhanced WxH     an enhanced frame of the fed size arrives
//   depthcue_v4l2_e2e_client URI wait lost|connected SECONDS
//   depthcue_v4l2_e2e_client URI counters FILE LOST RETURNED
//       the V4L2 capture counters in the device's statistics: two streams (left
//       /dev/video10, right /dev/video11) that received frames, pairs formed, exactly
//       LOST camera-lost and RETURNED camera-back events counted, and no counter below
//       the values FILE holds from the previous call (then FILE gets the new ones)
// Exit 0 on success; 1 with one line saying what was wrong.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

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
// The counters that must never go down, in a fixed order (FILE holds them one a line).
std::vector<unsigned long long> monotonic_counters(const protocol::Statistics& st) {
  std::vector<unsigned long long> v;
  for (const auto& c : st.capture.streams)
    for (std::uint64_t x : {c.frames_received, c.frames_failed, c.frames_missing, c.frames_unpaired})
      v.push_back(x);
  for (std::uint64_t x : {st.capture.pairs, st.capture.unpaired_left, st.capture.unpaired_right,
                          st.capture.out_of_order, st.capture.camera_lost, st.capture.camera_returned})
    v.push_back(x);
  return v;
}

int check_counters(host::Device& dev, const std::string& file, unsigned long long lost, unsigned long long returned) {
  protocol::Statistics st;
  Status s = dev.get_statistics(&st);
  if (!s.is_ok()) return fail("statistics: " + s.to_string());
  const auto& cap = st.capture;
  for (const auto& c : cap.streams)
    std::printf("client: capture %s %s: received %llu, failed %llu, missing %llu, unpaired %llu\n", c.role.c_str(),
                c.name.c_str(), static_cast<unsigned long long>(c.frames_received),
                static_cast<unsigned long long>(c.frames_failed), static_cast<unsigned long long>(c.frames_missing),
                static_cast<unsigned long long>(c.frames_unpaired));
  std::printf("client: capture pairs %llu, unpaired %llu + %llu, out of order %llu, max skew %.0f us, camera lost %llu, "
              "back %llu\n",
              static_cast<unsigned long long>(cap.pairs), static_cast<unsigned long long>(cap.unpaired_left),
              static_cast<unsigned long long>(cap.unpaired_right), static_cast<unsigned long long>(cap.out_of_order),
              cap.max_pair_skew_us, static_cast<unsigned long long>(cap.camera_lost),
              static_cast<unsigned long long>(cap.camera_returned));
  if (cap.source_kind != "v4l2") return fail("capture.source_kind is '" + cap.source_kind + "', not v4l2");
  if (cap.streams.size() != 2) return fail("capture has " + std::to_string(cap.streams.size()) + " streams, not 2");
  const char* roles[2] = {"left", "right"};
  const char* nodes[2] = {"/dev/video10", "/dev/video11"};
  for (int i = 0; i < 2; ++i) {
    const auto& c = cap.streams[static_cast<std::size_t>(i)];
    if (c.role != roles[i] || c.name != nodes[i])
      return fail("capture stream " + std::to_string(i) + " is " + c.role + " " + c.name + ", not " + roles[i] + " " +
                  nodes[i]);
    if (c.frames_received == 0) return fail(std::string("no frame counted from ") + nodes[i]);
    if (c.frames_unpaired != (i == 0 ? cap.unpaired_left : cap.unpaired_right))
      return fail(std::string("the ") + roles[i] + " stream's unpaired count differs from the pairing's");
  }
  if (cap.pairs == 0) return fail("no pair counted");
  if (cap.camera_lost != lost || cap.camera_returned != returned)
    return fail("camera lost " + std::to_string(cap.camera_lost) + " / back " + std::to_string(cap.camera_returned) +
                " times, expected " + std::to_string(lost) + " / " + std::to_string(returned));
  const auto now = monotonic_counters(st);
  std::vector<unsigned long long> before;
  {
    std::ifstream in(file);
    unsigned long long x;
    while (in >> x) before.push_back(x);
  }
  if (!before.empty()) {
    if (before.size() != now.size())
      return fail(file + " holds " + std::to_string(before.size()) + " counters, now " + std::to_string(now.size()));
    for (std::size_t i = 0; i < now.size(); ++i)
      if (now[i] < before[i])
        return fail("capture counter " + std::to_string(i) + " went down: " + std::to_string(before[i]) + " -> " +
                    std::to_string(now[i]));
    if (now[0] <= before[0] && returned > 0)
      return fail("no new left frame counted since the previous check");
  }
  std::ofstream out(file, std::ios::trunc);
  for (auto x : now) out << x << "\n";
  if (!out) return fail("cannot write " + file);
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s URI raw|enhanced WxH | URI wait lost|connected SECONDS | URI counters FILE LOST RETURNED\n",
                 argv[0]);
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
  if (cmd == "counters" && argc == 6)
    return check_counters(*dev, argv[3], std::strtoull(argv[4], nullptr, 10), std::strtoull(argv[5], nullptr, 10));
  std::fprintf(stderr, "%s: unknown command\n", argv[0]);
  return 2;
}
