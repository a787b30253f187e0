// The record framing as a host reads it from a device (host/sdk's read loop):
// headers, messages, FRAME headers and a frame's payload reassembled from FRAME
// and FRAME_DATA records, over a stream that hands out a few bytes at a time;
// and the same bytes as one datagram (discovery). Input: one byte that sets the
// stream's chunk size (1..16), then the stream.
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include <google/protobuf/stubs/logging.h>

#include "depthcue/protocol/adapter.h"
#include "depthcue/protocol/framing.h"
#include "fuzz_check.h"
#include "protocol/memory_stream.h"

namespace v1 = depthcue::v1;
using depthcue::protocol::MessageType;

namespace {

// Small limits: the same checks, with sizes the fuzzer reaches.
depthcue::protocol::FramingLimits small_limits() {
  depthcue::protocol::FramingLimits l;
  l.max_message_bytes = 4096;
  l.max_chunk_bytes = 4096;
  l.max_frame_bytes = 1 << 16;
  return l;
}

void parse_message(MessageType type, const std::string& msg) {
  switch (type) {
    case MessageType::kResponse: {
      v1::Response r;
      if (r.ParseFromString(msg) && r.has_result()) (void)depthcue::protocol::from_proto(r.result());
      break;
    }
    case MessageType::kEvent: {
      v1::Event e;
      depthcue::protocol::Event ev;
      if (e.ParseFromString(msg)) (void)depthcue::protocol::from_proto(e, &ev);
      break;
    }
    case MessageType::kHelloReply: {
      v1::HelloReply r;
      if (r.ParseFromString(msg)) {
        depthcue::protocol::Capabilities c;
        depthcue::protocol::from_proto(r.capabilities(), &c);
      }
      break;
    }
    case MessageType::kGoodbye: {
      v1::Goodbye g;
      if (g.ParseFromString(msg)) (void)depthcue::protocol::from_proto(g.reason());
      break;
    }
    case MessageType::kDiscoveryReply: {
      v1::DiscoveryReply r;
      (void)r.ParseFromString(msg);
      break;
    }
    default: break;
  }
}

}  // namespace

// protobuf logs every string field with invalid UTF-8 it refuses: not news here.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const depthcue::protocol::FramingLimits limits = small_limits();
  if (size == 0) return 0;
  const std::size_t chunk = 1 + data[0] % 16;
  ++data;
  --size;

  // As one datagram.
  {
    depthcue::protocol::RecordHeader h;
    std::string msg;
    if (depthcue::protocol::decode_record(data, size, limits, &h, &msg).is_ok()) {
      DEPTHCUE_FUZZ_CHECK(msg.size() == h.message_bytes, "datagram message size");
      DEPTHCUE_FUZZ_CHECK(depthcue::protocol::kRecordHeaderBytes + h.message_bytes + h.payload_bytes == size,
                          "datagram sizes add up");
      parse_message(h.type, msg);
    }
  }

  // As a stream.
  depthcue::protocol::testing::MemoryStream stream(std::vector<std::uint8_t>(data, data + size), chunk);
  depthcue::protocol::RecordReader reader(stream, limits);
  depthcue::protocol::FrameAssembler assembler;
  std::uint64_t frame_bytes = 0;
  // MemoryStream never waits, but the reader reads nothing with no time left.
  const std::chrono::milliseconds t(1000);
  for (;;) {
    depthcue::protocol::RecordHeader h;
    bool closed = false;
    if (!reader.read_header(&h, t, &closed).is_ok() || closed) break;
    DEPTHCUE_FUZZ_CHECK(h.message_bytes <= limits.max_message_bytes, "message limit");
    DEPTHCUE_FUZZ_CHECK(h.payload_bytes <= limits.max_chunk_bytes, "chunk limit");
    std::string msg;
    if (!reader.read_message(h, &msg, t).is_ok()) break;
    DEPTHCUE_FUZZ_CHECK(msg.size() == h.message_bytes, "message size");
    if (h.type == MessageType::kFrame || h.type == MessageType::kFrameData) {
      if (h.type == MessageType::kFrame) {
        v1::FrameHeader fh;
        if (!fh.ParseFromString(msg)) break;
        depthcue::protocol::FrameMeta meta;
        if (!depthcue::protocol::from_proto(fh, &meta, limits.max_frame_bytes).is_ok()) break;
        if (!assembler.begin(meta.payload_bytes, limits.max_frame_bytes).is_ok()) break;
        frame_bytes = meta.payload_bytes;
        DEPTHCUE_FUZZ_CHECK(frame_bytes <= limits.max_frame_bytes, "frame limit");
      }
      if (h.payload_bytes > 0 || h.type == MessageType::kFrameData) {
        std::uint8_t* dst = nullptr;
        if (!assembler.reserve(h.payload_bytes, &dst).is_ok()) break;
        if (!reader.read_payload(h, dst, t).is_ok()) break;
        assembler.commit(h.payload_bytes);
      }
      if (assembler.complete()) {
        const std::vector<std::uint8_t> payload = assembler.take();
        DEPTHCUE_FUZZ_CHECK(payload.size() == frame_bytes, "reassembled frame size");
        DEPTHCUE_FUZZ_CHECK(!assembler.in_progress(), "assembler reset after take");
      }
    } else {
      DEPTHCUE_FUZZ_CHECK(h.payload_bytes == 0, "only frames carry a payload");
      parse_message(h.type, msg);
    }
  }
  return 0;
}
