// depthcue: the byte framing of the control protocol (docs/PROTOCOL.md, "Framing").
//
// A connection is a sequence of records. Each record is a 16-byte header, a
// protobuf message of the type the header names, and an optional binary payload:
//
//   offset  size  field
//   0       4     magic "DCUE" (0x44 0x43 0x55 0x45)
//   4       1     framing version (1)
//   5       1     message type (MessageType; anything else is an error)
//   6       2     flags, little-endian (reserved: 0)
//   8       4     message length in bytes, little-endian, <= max_message_bytes
//   12      4     payload length in bytes, little-endian, <= max_chunk_bytes
//
// Frames larger than one record's payload continue in FRAME_DATA records; other
// records may come between them (so a control reply never waits behind a whole
// frame), but never another FRAME. The limits are hard: a header beyond them ends
// the connection. Nothing here knows about TCP: the same records travel over any
// ByteStream (TCP now, USB bulk endpoints later) and in UDP datagrams (discovery).
//
// Thread-safety: RecordReader and RecordWriter are thread-bound (one reader
// thread, one writer thread per stream); FrameAssembler is a value type.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "depthcue/protocol/byte_stream.h"
#include "depthcue/status.h"

namespace depthcue::protocol {

/// The header's type byte; the numbers are depthcue.v1.MessageType's.
enum class MessageType : std::uint8_t {
  kHello = 1,
  kHelloReply = 2,
  kRequest = 3,
  kResponse = 4,
  kEvent = 5,
  kFrame = 6,
  kFrameData = 7,
  kHeartbeat = 8,
  kGoodbye = 9,
  kDiscoveryProbe = 10,
  kDiscoveryReply = 11,
  kAuthChallenge = 12,
  kAuthResponse = 13,
};
const char* to_string(MessageType t);  ///< "HELLO", "FRAME_DATA", ...

constexpr std::uint8_t kRecordMagic[4] = {'D', 'C', 'U', 'E'};
constexpr std::uint8_t kFramingVersion = 1;
constexpr std::size_t kRecordHeaderBytes = 16;

/// Hard size limits. Both sides enforce them on every record they read and
/// refuse to write a record beyond them.
struct FramingLimits {
  std::uint32_t max_message_bytes = 1u << 20;        ///< one record's protobuf message (1 MiB)
  std::uint32_t max_chunk_bytes = 1u << 20;          ///< one record's payload (1 MiB)
  std::uint64_t max_frame_bytes = 256ull << 20;      ///< one frame's payload, all records (256 MiB)
};

struct RecordHeader {
  MessageType type = MessageType::kHeartbeat;
  std::uint16_t flags = 0;
  std::uint32_t message_bytes = 0;
  std::uint32_t payload_bytes = 0;
};

void encode_record_header(const RecordHeader& h, std::uint8_t out[kRecordHeaderBytes]);
/// Checks magic, version, type, flags and both lengths against `limits`; every
/// failure is kBadFormat with a message that says which and by how much.
Status decode_record_header(const std::uint8_t in[kRecordHeaderBytes], const FramingLimits& limits,
                            RecordHeader* out);

/// Reads records from a stream.
class RecordReader {
 public:
  RecordReader(ByteStream& stream, FramingLimits limits) : stream_(stream), limits_(limits) {}

  /// Waits at most `idle_timeout` for a record to begin (kTimeout "nothing from
  /// ..." if none), then reads and checks its header; once begun, each further
  /// byte must follow within `rest_timeout` (default: idle_timeout), else kTimeout
  /// "truncated ...". An orderly end of stream before any byte: ok with *closed =
  /// true. A record cut short: kIoError "connection closed after 7 of 16 bytes of
  /// a record header".
  Status read_header(RecordHeader* header, std::chrono::milliseconds idle_timeout, bool* closed,
                     std::chrono::milliseconds rest_timeout = std::chrono::milliseconds(0));
  /// Reads the header's message (`header.message_bytes`).
  Status read_message(const RecordHeader& header, std::string* message,
                      std::chrono::milliseconds timeout);
  /// Reads the header's payload into `dst` (room for `header.payload_bytes`).
  Status read_payload(const RecordHeader& header, std::uint8_t* dst,
                      std::chrono::milliseconds timeout);
  /// Reads and discards the payload.
  Status skip_payload(const RecordHeader& header, std::chrono::milliseconds timeout);
  const FramingLimits& limits() const { return limits_; }
  std::uint64_t bytes_read() const { return bytes_read_; }

  /// Once a record's first byte has arrived, the whole record (header, message
  /// and payload) must arrive within `timeout`, however steadily its bytes
  /// trickle in; else kTimeout "truncated record ...". 0 (the default): no
  /// limit but each read's own timeout.
  void set_record_timeout(std::chrono::milliseconds timeout) { record_timeout_ = timeout; }
  /// Every read ends by `deadline` (kTimeout "... deadline"), whatever its own
  /// timeout; time_point{} (the default) for none. For a handshake that must be
  /// complete within a fixed time of the connection's start.
  void set_deadline(std::chrono::steady_clock::time_point deadline) { deadline_ = deadline; }

 private:
  using Clock = std::chrono::steady_clock;
  Status read_exact(void* dst, std::size_t size, std::chrono::milliseconds timeout, const char* what,
                    bool* closed_at_start, std::chrono::milliseconds rest_timeout = std::chrono::milliseconds(0),
                    bool starts_record = false);
  ByteStream& stream_;
  FramingLimits limits_;
  std::uint64_t bytes_read_ = 0;
  std::chrono::milliseconds record_timeout_{0};
  Clock::time_point deadline_{};
  Clock::time_point record_deadline_{};  // while a record is being read and record_timeout_ > 0
  bool in_record_ = false;
};

/// Writes records to a stream. One record is one write_all call (header, message
/// and payload as separate buffers: no copy of the payload).
class RecordWriter {
 public:
  RecordWriter(ByteStream& stream, FramingLimits limits) : stream_(stream), limits_(limits) {}
  Status write(MessageType type, const std::string& message, const std::uint8_t* payload,
               std::size_t payload_bytes, std::chrono::milliseconds timeout);
  std::uint64_t bytes_written() const { return bytes_written_; }
  const FramingLimits& limits() const { return limits_; }

 private:
  ByteStream& stream_;
  FramingLimits limits_;
  std::uint64_t bytes_written_ = 0;
};

/// Builds one record in memory (for datagrams and tests).
std::vector<std::uint8_t> encode_record(MessageType type, const std::string& message,
                                        const std::uint8_t* payload = nullptr,
                                        std::size_t payload_bytes = 0);
/// Parses one whole record from memory (a datagram): the sizes must add up exactly.
Status decode_record(const std::uint8_t* data, std::size_t size, const FramingLimits& limits,
                     RecordHeader* header, std::string* message);

/// Reassembles a frame's payload from its FRAME and FRAME_DATA records.
class FrameAssembler {
 public:
  /// Starts a frame of `total_bytes`; kBadFormat if one is in progress or the
  /// size exceeds `max_frame_bytes`.
  Status begin(std::uint64_t total_bytes, std::uint64_t max_frame_bytes);
  /// Where the next `n` payload bytes go; kBadFormat if no frame is in progress
  /// or `n` is more than what is left.
  Status reserve(std::uint32_t n, std::uint8_t** dst);
  void commit(std::uint32_t n) { filled_ += n; }
  bool in_progress() const { return active_; }
  bool complete() const { return active_ && filled_ == buffer_.size(); }
  std::uint64_t remaining() const { return buffer_.size() - filled_; }
  /// Hands the complete payload over and resets.
  std::vector<std::uint8_t> take();
  void reset();

 private:
  std::vector<std::uint8_t> buffer_;
  std::size_t filled_ = 0;
  bool active_ = false;
};

}  // namespace depthcue::protocol
