// depthcue-soak-store-saver: the device's configuration store alone
// (device/service/src/config_store.cpp, the code depthcued saves with), for the
// soak's kill -9 tries at a few milliseconds each (save_kill.h).
//
//   depthcue-soak-store-saver CONFIG_DIR MARKER [--once]
//
// Loads CONFIG_DIR as depthcued does (ConfigStore::load()), then one thread
// changes the configuration without pause (the focus distances of
// store_saver_protocol.h, the aperture) while the main thread saves it without
// pause; after the first save it writes its load() origin into MARKER (a
// temporary and a rename). It runs until it is killed. With --once: one change
// (focus 2.5 m), one save, the marker, exit 0.
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>

#include "depthcue/device/config_store.h"
#include "store_saver_protocol.h"

namespace {

using namespace depthcue;

Status set_focus(device::ConfigStore& store, float focus_m, float aperture_mm) {
  std::shared_ptr<const device::ConfigSnapshot> result;
  std::vector<std::string> changed;
  std::string field;
  return store.update(
      [&](const protocol::DeviceConfig& current, protocol::DeviceConfig* next, std::string*) {
        *next = current;
        next->params.focus_distance_m = focus_m;
        next->params.aperture_mm = aperture_mm;
        return Status::ok();
      },
      nullptr, "depthcue-soak-store-saver", &result, &changed, &field);
}

bool write_marker(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".part";
  FILE* f = std::fopen(tmp.c_str(), "w");
  if (!f) return false;
  const bool ok = std::fputs(text.c_str(), f) >= 0;
  return std::fclose(f) == 0 && ok && std::rename(tmp.c_str(), path.c_str()) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3 || (argc == 4 && std::strcmp(argv[3], "--once") != 0) || argc > 4) {
    std::fprintf(stderr, "usage: depthcue-soak-store-saver CONFIG_DIR MARKER [--once]\n");
    return 2;
  }
  device::ConfigStore store(argv[1]);
  store.load();
  const std::string origin = store.origin() + "\n";
  if (argc == 4) {
    Status s = set_focus(store, 2.5f, 8.0f);
    if (s.is_ok()) s = store.save(nullptr, nullptr);
    if (!s.is_ok() || !write_marker(argv[2], origin)) {
      std::fprintf(stderr, "depthcue-soak-store-saver: %s\n", s.to_string().c_str());
      return 1;
    }
    return 0;
  }
  std::thread setter([&store] {
    for (std::uint64_t i = 0;; ++i)
      if (!set_focus(store, soak::store_saver::focus_value(i), i % 2 ? 6.0f : 9.0f).is_ok()) std::_Exit(1);
  });
  setter.detach();  // it runs until the process is killed
  for (bool first = true;; first = false) {
    if (Status s = store.save(nullptr, nullptr); !s.is_ok()) {
      std::fprintf(stderr, "depthcue-soak-store-saver: %s\n", s.to_string().c_str());
      std::_Exit(1);
    }
    if (first && !write_marker(argv[2], origin)) std::_Exit(1);
  }
}
