// The `PATH=VALUE` assignments of `depthcue-ctl set` (parse_assignment), the
// dotted paths of `depthcue-ctl get` (get_value_text, is_config_path), and the
// device's side of the SetConfig the assignments make (apply_update).
// Input: text, one assignment per line (the first 4: one covers the parser, a
// few cover how assignments add up; more only slow the target down).
//
// Beyond "no crash": every path an assignment accepts is a configuration path
// that `get` reads back.
#include <cstdint>
#include <string>
#include <vector>

#include "depthcue/protocol/adapter.h"
#include "fuzz_check.h"

namespace v1 = depthcue::v1;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  depthcue::protocol::ConfigUpdate update;
  const depthcue::protocol::DeviceConfig defaults;
  std::size_t start = 0;
  for (int lines = 0; lines < 4 && start <= text.size(); ++lines) {
    const std::size_t nl = text.find('\n', start);
    const std::string line = text.substr(start, nl == std::string::npos ? std::string::npos : nl - start);
    const auto eq = line.find('=');
    // As `get PATH` reads it.
    const std::string path = eq == std::string::npos ? line : line.substr(0, eq);
    std::string value;
    const depthcue::Status g = depthcue::protocol::get_value_text(defaults, path, &value);
    DEPTHCUE_FUZZ_CHECK(g.is_ok() == (path.empty() || depthcue::protocol::is_config_path(path)),
                        "get and is_config_path agree on '" + path + "'");
    if (depthcue::protocol::parse_assignment(line, &update).is_ok()) {
      DEPTHCUE_FUZZ_CHECK(depthcue::protocol::is_config_path(path), "an assigned path is a configuration path: " + path);
      DEPTHCUE_FUZZ_CHECK(depthcue::protocol::get_value_text(update.values, path, &value).is_ok(),
                          "an assigned path reads back: " + path);
    }
    if (nl == std::string::npos) break;
    start = nl + 1;
  }
  if (update.paths.empty()) return 0;
  // The request depthcue-ctl sends, as the device applies it.
  v1::SetConfigRequest req;
  depthcue::protocol::to_proto(update, &req);
  depthcue::protocol::DeviceConfig next;
  std::vector<std::string> changed;
  std::string field;
  if (depthcue::protocol::apply_update(defaults, req, &next, &changed, &field).is_ok())
    DEPTHCUE_FUZZ_CHECK(depthcue::protocol::validate(next, &field).is_ok(), "an accepted update validates");
  return 0;
}
