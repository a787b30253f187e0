// A v4l2loopback "stereo camera" for the end-to-end VM test (vm_depthcued_e2e.sh):
// feeds the Middlebury cones pair (cropped) to a left and a right loopback node at a
// steady pace until SIGTERM/SIGINT or --seconds, like two synchronised cameras.
//   depthcue_v4l2_feed [--size WxH] [--fps F] [--seconds S] [--ready FILE] LEFT_DEV RIGHT_DEV
// --size crops the views (top left; default the full DEPTHCUE_VM_FRAME_WIDTH x _HEIGHT).
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>

#include <linux/videodev2.h>

#include "vm_test_util.h"

using namespace depthcue;
using namespace depthcue::capture::v4l2::testing;

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
constexpr int kFullW = DEPTHCUE_VM_FRAME_WIDTH, kFullH = DEPTHCUE_VM_FRAME_HEIGHT;

}  // namespace

int main(int argc, char** argv) {
  double fps = 10, seconds = 600;
  int w = kFullW, h = kFullH;
  std::string ready, devs[2];
  int ndev = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--size" && i + 1 < argc) {
      if (std::sscanf(argv[++i], "%dx%d", &w, &h) != 2 || w < 16 || h < 16 || w > kFullW || h > kFullH || w % 2) {
        std::fprintf(stderr, "%s: --size %s: expected WxH within %dx%d, W even\n", argv[0], argv[i], kFullW, kFullH);
        return 2;
      }
    } else if (a == "--fps" && i + 1 < argc) fps = std::atof(argv[++i]);
    else if (a == "--seconds" && i + 1 < argc) seconds = std::atof(argv[++i]);
    else if (a == "--ready" && i + 1 < argc) ready = argv[++i];
    else if (ndev < 2 && a.rfind("--", 0) != 0) devs[ndev++] = a;
    else {
      std::fprintf(stderr, "usage: %s [--size WxH] [--fps F] [--seconds S] [--ready FILE] LEFT_DEV RIGHT_DEV\n", argv[0]);
      return 2;
    }
  }
  if (ndev != 2 || !(fps > 0)) {
    std::fprintf(stderr, "%s: need a left and a right device and fps > 0\n", argv[0]);
    return 2;
  }
  std::vector<WriterOutput> out(2);
  out[0] = {devs[0], w, h, V4L2_PIX_FMT_GREY, {to_grey(crop(load_rgb("cones", "im2", kFullW, kFullH), w, h))}, false};
  out[1] = {devs[1], w, h, V4L2_PIX_FMT_GREY, {to_grey(crop(load_rgb("cones", "im6", kFullW, kFullH), w, h))}, false};
  PacedWriter writer(out, fps);
  Status s = writer.start();
  if (!s.is_ok()) {
    std::fprintf(stderr, "feed: %s\n", s.to_string().c_str());
    return 1;
  }
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  if (!ready.empty()) std::ofstream(ready) << "ready\n";
  std::printf("feed: %s + %s, GREY %dx%d at %g fps\n", devs[0].c_str(), devs[1].c_str(), w, h, fps);
  std::fflush(stdout);
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!g_stop && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  writer.stop();
  std::printf("feed: stopped after %llu frames%s%s\n", static_cast<unsigned long long>(writer.ticks()),
              writer.last_error().empty() ? "" : ", last error: ", writer.last_error().c_str());
  return 0;
}
