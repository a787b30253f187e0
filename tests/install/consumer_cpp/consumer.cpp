// An integrator's C++ program against an installed depthcue: the core
// (depthcue::core: Params and their validation) and the host SDK (depthcue::host:
// connect, the device's identity, a stream, the statistics). Exit 0 and one line
// "consumer_cpp: ..." on stdout when every check holds; 1 and the failed check on
// stderr otherwise.
//
//   consumer_cpp URI
#include <depthcue/host/device.h>
#include <depthcue/params.h>
#include <depthcue/version.h>

#include <chrono>
#include <cstdio>
#include <string>

namespace {

int fail(const std::string& what) {
  std::fprintf(stderr, "consumer_cpp: %s\n", what.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) return fail("usage: consumer_cpp URI");
  // The headers, the CMake package and the library are one version.
  if (std::string(DEPTHCUE_VERSION_STRING) != DEPTHCUE_PACKAGE_VERSION)
    return fail(std::string("depthcue/version.h says ") + DEPTHCUE_VERSION_STRING + ", the CMake package " +
                DEPTHCUE_PACKAGE_VERSION);

  // The core: the defaults are valid, a bad value is refused naming its field.
  depthcue::Params params;
  if (!depthcue::validate(params).is_ok()) return fail("the default Params do not validate");
  params.levels = 0;
  const depthcue::Status bad = depthcue::validate(params);
  if (bad.is_ok() || bad.message().find("levels") == std::string::npos)
    return fail("levels = 0 is not refused by name: " + bad.to_string());

  // The SDK against the live device.
  depthcue::host::ConnectOptions options;
  options.client_name = "consumer_cpp";
  depthcue::Status st;
  auto dev = depthcue::host::Device::connect(argv[1], options, &st);
  if (!dev) return fail("connect: " + st.to_string());
  const depthcue::protocol::DeviceInfo info = dev->info();
  if (info.identity.firmware_version != DEPTHCUE_VERSION_STRING)
    return fail("the device says version " + info.identity.firmware_version);
  depthcue::protocol::SubscribeOptions so;
  so.stream = depthcue::protocol::StreamKind::kEnhanced;
  so.codec = depthcue::protocol::Codec::kRaw;
  auto sub = dev->subscribe(so, &st);
  if (!sub) return fail("subscribe: " + st.to_string());
  int frames = 0;
  depthcue::host::Frame f;
  for (; frames < 3; ++frames) {
    if (!sub->next(&f, std::chrono::milliseconds(10000))) return fail("no frame " + std::to_string(frames));
    if (f.meta.width_px <= 0 || f.payload.size() < static_cast<std::size_t>(f.meta.width_px) * 3)
      return fail("frame " + std::to_string(frames) + " is empty");
  }
  depthcue::protocol::Statistics stats;
  if (!(st = dev->get_statistics(&stats)).is_ok()) return fail("statistics: " + st.to_string());
  std::string sdk_version;
  for (const auto& c : stats.connections)
    if (c.client_name == "consumer_cpp") sdk_version = c.sdk_version;
  if (sdk_version != DEPTHCUE_VERSION_STRING) return fail("the device saw SDK version '" + sdk_version + "'");
  std::printf("consumer_cpp: version %s, device %s, %d frames of %dx%d\n", DEPTHCUE_VERSION_STRING,
              info.identity.firmware_version.c_str(), frames, f.meta.width_px, f.meta.height_px);
  return 0;
}
