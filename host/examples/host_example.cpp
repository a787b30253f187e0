// depthcue host SDK example: connect, show the device, focus, stream, save a frame.
//
//   depthcue-host-example [tcp://HOST:PORT] [FRAMES]    (default tcp://127.0.0.1:7530, 30)
//
// Writes the last enhanced frame it received to enhanced.ppm.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "depthcue/host/device.h"
#include "depthcue/io/pnm.h"

int main(int argc, char** argv) {
  using namespace depthcue;
  const std::string uri = argc > 1 ? argv[1] : "tcp://127.0.0.1:7530";
  const int frames = argc > 2 ? std::atoi(argv[2]) : 30;

  Status st;
  host::ConnectOptions opt;
  opt.client_name = "depthcue-host-example";
  auto dev = host::Device::connect(uri, opt, &st);
  if (!dev) {
    std::fprintf(stderr, "depthcue-host-example: %s\n", st.to_string().c_str());
    return 1;
  }
  const auto info = dev->info();
  std::printf("%s %s (firmware %s), %s, backend %s\n", info.identity.model.c_str(), info.identity.serial.c_str(),
              info.identity.firmware_version.c_str(), info.source.c_str(), info.backend.c_str());

  // Events (configuration changes, camera lost/back) arrive on an SDK thread.
  dev->set_event_callback([](const protocol::Event& e) { std::printf("event: %s\n", e.describe().c_str()); });

  if (Status s = dev->set_focus_distance_m(4.0f); !s.is_ok())
    std::fprintf(stderr, "set focus: %s\n", s.to_string().c_str());

  protocol::SubscribeOptions so;
  so.stream = protocol::StreamKind::kEnhanced;
  so.codec = protocol::Codec::kRaw;
  auto sub = dev->subscribe(so, &st);
  if (!sub) {
    std::fprintf(stderr, "subscribe: %s\n", st.to_string().c_str());
    return 1;
  }
  host::Frame f;
  ImageU8 image;
  int got = 0;
  while (got < frames && sub->next(&f, std::chrono::seconds(5))) {
    ++got;
    std::printf("frame %llu (generation %llu): %dx%d, %.1f ms capture to here, transport %.2f ms\n",
                static_cast<unsigned long long>(f.meta.output_sequence),
                static_cast<unsigned long long>(f.meta.config_generation), f.meta.width_px, f.meta.height_px,
                f.end_to_end_ms(), f.transport_ms());
  }
  if (got == 0) {
    std::fprintf(stderr, "depthcue-host-example: no frame within 5 s\n");
    return 1;
  }
  if (Status s = f.to_rgb(&image); !s.is_ok() || !(s = io::write_pnm("enhanced.ppm", image.cview())).is_ok()) {
    std::fprintf(stderr, "depthcue-host-example: %s\n", s.to_string().c_str());
    return 1;
  }
  std::printf("wrote enhanced.ppm (%d frames received, %llu dropped on the host)\n", got,
              static_cast<unsigned long long>(sub->dropped_on_host()));
  return 0;
}
