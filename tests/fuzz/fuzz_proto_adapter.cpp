// The protobuf adapter (sdk/protocol/src/adapter.cpp): protobuf bytes from a peer
// -> the generated type -> the domain type, as the device reads a client's
// requests and the host SDK reads the device's replies, events and frames.
// Input: one byte that picks the message type, then the message's bytes.
//
// Beyond "no crash": a configuration the adapter accepts and validate() passes
// converts back and forth without change, and a SetConfig the device accepts
// gives a configuration that validates.
#include <cstdint>
#include <string>
#include <vector>

#include <google/protobuf/stubs/logging.h>

#include "depthcue/protocol/adapter.h"
#include "fuzz_check.h"

namespace v1 = depthcue::v1;

namespace {

void check_round_trip(const depthcue::protocol::DeviceConfig& c) {
  v1::Configuration again;
  depthcue::protocol::to_proto(c, &again);
  depthcue::protocol::DeviceConfig back;
  std::string field;
  const depthcue::Status s = depthcue::protocol::from_proto(again, &back, &field);
  DEPTHCUE_FUZZ_CHECK(s.is_ok(), "an accepted configuration converts back: " + s.message());
  const depthcue::Status v = depthcue::protocol::validate(back, &field);
  DEPTHCUE_FUZZ_CHECK(v.is_ok(), "an accepted configuration validates after a round trip: " + v.message());
  const std::vector<std::string> changed = depthcue::protocol::changed_paths(c, back);
  DEPTHCUE_FUZZ_CHECK(changed.empty(), "a round trip changes " + (changed.empty() ? "" : changed.front()));
}

}  // namespace

// protobuf logs every string field with invalid UTF-8 it refuses: not news here.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const int kind = data[0] % 9;
  const void* bytes = data + 1;
  const int n = static_cast<int>(size - 1);
  std::string field;
  switch (kind) {
    case 0: {  // GetConfigResponse / SetConfigResponse / ResetConfigResponse's config (host side)
      v1::Configuration m;
      if (!m.ParseFromArray(bytes, n)) return 0;
      depthcue::protocol::DeviceConfig c;
      if (!depthcue::protocol::from_proto(m, &c, &field).is_ok()) return 0;
      if (!depthcue::protocol::validate(c, &field).is_ok()) return 0;
      check_round_trip(c);
      (void)depthcue::protocol::to_json(c, false);
      break;
    }
    case 1: {  // SetConfig (device side)
      v1::SetConfigRequest m;
      if (!m.ParseFromArray(bytes, n)) return 0;
      depthcue::protocol::DeviceConfig next;
      std::vector<std::string> changed;
      const depthcue::protocol::DeviceConfig current;
      if (!depthcue::protocol::apply_update(current, m, &next, &changed, &field).is_ok()) return 0;
      DEPTHCUE_FUZZ_CHECK(depthcue::protocol::validate(next, &field).is_ok(), "an accepted SetConfig validates");
      check_round_trip(next);
      break;
    }
    case 2: {  // Subscribe (device side)
      v1::SubscribeRequest m;
      if (!m.ParseFromArray(bytes, n)) return 0;
      depthcue::protocol::SubscribeOptions o;
      if (depthcue::protocol::from_proto(m, &o, &field).is_ok()) (void)depthcue::protocol::normalise(&o, &field);
      break;
    }
    case 3: {  // FRAME header (host side)
      v1::FrameHeader m;
      if (!m.ParseFromArray(bytes, n)) return 0;
      depthcue::protocol::FrameMeta meta;
      if (depthcue::protocol::from_proto(m, &meta, std::uint64_t{256} << 20).is_ok()) {
        DEPTHCUE_FUZZ_CHECK(meta.payload_bytes <= (std::uint64_t{256} << 20), "frame limit");
        (void)depthcue::protocol::to_json(meta);
      }
      break;
    }
    case 4: {  // EVENT (host side)
      v1::Event m;
      if (!m.ParseFromArray(bytes, n)) return 0;
      depthcue::protocol::Event e;
      if (depthcue::protocol::from_proto(m, &e).is_ok()) (void)depthcue::protocol::to_json(e);
      break;
    }
    case 5: {  // a Result in any reply
      v1::Result m;
      if (!m.ParseFromArray(bytes, n)) return 0;
      (void)depthcue::protocol::to_status(depthcue::protocol::from_proto(m));
      break;
    }
    case 6: {  // GetInfo (host side)
      v1::GetInfoResponse m;
      if (!m.ParseFromArray(bytes, n)) return 0;
      depthcue::protocol::DeviceInfo info;
      depthcue::protocol::from_proto(m, &info);
      (void)depthcue::protocol::to_json(info);
      break;
    }
    case 7: {  // GetStatistics (host side)
      v1::Statistics m;
      if (!m.ParseFromArray(bytes, n)) return 0;
      depthcue::protocol::Statistics s;
      depthcue::protocol::from_proto(m, &s);
      (void)depthcue::protocol::to_json(s);
      break;
    }
    case 8: {  // HELLO_REPLY (host side)
      v1::HelloReply m;
      if (!m.ParseFromArray(bytes, n)) return 0;
      depthcue::protocol::Capabilities c;
      depthcue::protocol::from_proto(m.capabilities(), &c);
      depthcue::protocol::DeviceIdentity id;
      depthcue::protocol::from_proto(m.identity(), &id);
      (void)depthcue::protocol::from_proto(m.result());
      break;
    }
  }
  return 0;
}
