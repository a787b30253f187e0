// The config file reader: persisted_config_from_json, what ConfigStore::load()
// runs on the bytes of config.json and config.last-good.json (up to 1 MiB).
// Input: the file's bytes.
//
// Beyond "no crash": what it accepts validates, and saves and loads again
// without change (a saved file always reads back).
#include <cstdint>
#include <string>
#include <vector>

#include "depthcue/protocol/adapter.h"
#include "fuzz_check.h"


extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  depthcue::protocol::DeviceConfig c;
  if (!depthcue::protocol::persisted_config_from_json(text, &c).is_ok()) return 0;
  std::string field;
  const depthcue::Status v = depthcue::protocol::validate(c, &field);
  DEPTHCUE_FUZZ_CHECK(v.is_ok(), "a loaded configuration validates: " + v.message());
  const std::string saved = depthcue::protocol::persisted_config_to_json(c, "2000-01-01T00:00:00Z");
  depthcue::protocol::DeviceConfig back;
  const depthcue::Status s = depthcue::protocol::persisted_config_from_json(saved, &back);
  DEPTHCUE_FUZZ_CHECK(s.is_ok(), "a saved configuration loads: " + s.message());
  const std::vector<std::string> changed = depthcue::protocol::changed_paths(c, back);
  DEPTHCUE_FUZZ_CHECK(changed.empty(), "save and load change " + (changed.empty() ? "" : changed.front()));
  return 0;
}
