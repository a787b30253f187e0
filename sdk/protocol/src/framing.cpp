#include "depthcue/protocol/framing.h"

#include <algorithm>
#include <cstdio>
#include <cstring>

namespace depthcue::protocol {
namespace {

void put_u16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint16_t get_u16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t get_u32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}
bool known_type(std::uint8_t t) { return t >= 1 && t <= 13; }

}  // namespace

const char* to_string(MessageType t) {
  switch (t) {
    case MessageType::kHello: return "HELLO";
    case MessageType::kHelloReply: return "HELLO_REPLY";
    case MessageType::kRequest: return "REQUEST";
    case MessageType::kResponse: return "RESPONSE";
    case MessageType::kEvent: return "EVENT";
    case MessageType::kFrame: return "FRAME";
    case MessageType::kFrameData: return "FRAME_DATA";
    case MessageType::kHeartbeat: return "HEARTBEAT";
    case MessageType::kGoodbye: return "GOODBYE";
    case MessageType::kDiscoveryProbe: return "DISCOVERY_PROBE";
    case MessageType::kDiscoveryReply: return "DISCOVERY_REPLY";
    case MessageType::kAuthChallenge: return "AUTH_CHALLENGE";
    case MessageType::kAuthResponse: return "AUTH_RESPONSE";
  }
  return "UNKNOWN";
}

void encode_record_header(const RecordHeader& h, std::uint8_t out[kRecordHeaderBytes]) {
  std::memcpy(out, kRecordMagic, 4);
  out[4] = kFramingVersion;
  out[5] = static_cast<std::uint8_t>(h.type);
  put_u16(out + 6, h.flags);
  put_u32(out + 8, h.message_bytes);
  put_u32(out + 12, h.payload_bytes);
}

Status decode_record_header(const std::uint8_t in[kRecordHeaderBytes], const FramingLimits& limits,
                            RecordHeader* out) {
  char buf[160];
  if (std::memcmp(in, kRecordMagic, 4) != 0) {
    std::snprintf(buf, sizeof buf,
                  "bad record magic %02x %02x %02x %02x (expected \"DCUE\"): not a depthcue peer, "
                  "or the stream lost its place",
                  in[0], in[1], in[2], in[3]);
    return {StatusCode::kBadFormat, buf};
  }
  if (in[4] != kFramingVersion)
    return {StatusCode::kBadFormat, "framing version " + std::to_string(in[4]) +
                                        " is not supported (this side speaks " +
                                        std::to_string(kFramingVersion) + ")"};
  if (!known_type(in[5]))
    return {StatusCode::kBadFormat, "unknown message type " + std::to_string(in[5])};
  const std::uint16_t flags = get_u16(in + 6);
  if (flags != 0)
    return {StatusCode::kBadFormat, "record flags " + std::to_string(flags) + " use reserved bits (must be 0)"};
  RecordHeader h;
  h.type = static_cast<MessageType>(in[5]);
  h.flags = flags;
  h.message_bytes = get_u32(in + 8);
  h.payload_bytes = get_u32(in + 12);
  if (h.message_bytes > limits.max_message_bytes)
    return {StatusCode::kBadFormat, std::string(to_string(h.type)) + " message length " +
                                        std::to_string(h.message_bytes) + " exceeds the limit of " +
                                        std::to_string(limits.max_message_bytes) + " bytes"};
  if (h.payload_bytes > limits.max_chunk_bytes)
    return {StatusCode::kBadFormat, std::string(to_string(h.type)) + " payload length " +
                                        std::to_string(h.payload_bytes) + " exceeds the limit of " +
                                        std::to_string(limits.max_chunk_bytes) + " bytes"};
  if (h.payload_bytes > 0 && h.type != MessageType::kFrame && h.type != MessageType::kFrameData)
    return {StatusCode::kBadFormat,
            std::string(to_string(h.type)) + " records carry no payload, this one has " +
                std::to_string(h.payload_bytes) + " bytes"};
  if (h.type == MessageType::kFrameData && h.message_bytes > 0)
    return {StatusCode::kBadFormat, "FRAME_DATA records carry no message"};
  *out = h;
  return Status::ok();
}

Status RecordReader::read_exact(void* dst, std::size_t size, std::chrono::milliseconds timeout,
                                const char* what, bool* closed_at_start, std::chrono::milliseconds rest_timeout,
                                bool starts_record) {
  auto* p = static_cast<std::uint8_t*>(dst);
  std::size_t done = 0;
  while (done < size) {
    std::size_t got = 0;
    auto t = done > 0 && rest_timeout.count() > 0 ? rest_timeout : timeout;
    // The record's and the caller's deadlines cap every wait.
    bool capped_by_record = false, capped_by_deadline = false;
    const auto now = Clock::now();
    auto cap = [&](Clock::time_point end, bool* flag) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - now);
      if (left < t) {
        t = std::max(left, std::chrono::milliseconds(0));
        *flag = true;
      }
    };
    if (in_record_) cap(record_deadline_, &capped_by_record);
    if (deadline_ != Clock::time_point{}) cap(deadline_, &capped_by_deadline);
    Status s = t.count() > 0 ? stream_.read_some(p + done, size - done, t, &got)
                             : Status(StatusCode::kTimeout, "no time left");
    if (!s.is_ok()) {
      if (s.code() == StatusCode::kTimeout && capped_by_record)
        return {StatusCode::kTimeout, "truncated record: " + std::to_string(done) + " of " + std::to_string(size) +
                                          " bytes of " + what + " when the record's " +
                                          std::to_string(record_timeout_.count()) +
                                          " ms were up (a record must be complete within them)"};
      if (s.code() == StatusCode::kTimeout && capped_by_deadline)
        return {StatusCode::kTimeout, "deadline passed with " + std::to_string(done) + " of " +
                                          std::to_string(size) + " bytes of " + what};
      if (s.code() == StatusCode::kTimeout && done > 0)
        return {StatusCode::kTimeout, "truncated " + std::string(what) + ": " + std::to_string(done) +
                                          " of " + std::to_string(size) + " bytes, then nothing for " +
                                          std::to_string(t.count()) + " ms"};
      return s;
    }
    if (got == 0) {
      if (done == 0 && closed_at_start) {
        *closed_at_start = true;
        return Status::ok();
      }
      return {StatusCode::kIoError, "connection closed after " + std::to_string(done) + " of " +
                                        std::to_string(size) + " bytes of " + what};
    }
    if (starts_record && done == 0 && record_timeout_.count() > 0) {
      record_deadline_ = Clock::now() + record_timeout_;
      in_record_ = true;
    }
    done += got;
    bytes_read_ += got;
  }
  return Status::ok();
}

Status RecordReader::read_header(RecordHeader* header, std::chrono::milliseconds idle_timeout,
                                 bool* closed, std::chrono::milliseconds rest_timeout) {
  *closed = false;
  in_record_ = false;  // the previous record is complete: its deadline no longer applies
  std::uint8_t raw[kRecordHeaderBytes];
  Status s = read_exact(raw, sizeof raw, idle_timeout, "a record header", closed, rest_timeout, true);
  if (!s.is_ok() || *closed) return s;
  return decode_record_header(raw, limits_, header);
}

Status RecordReader::read_message(const RecordHeader& header, std::string* message,
                                  std::chrono::milliseconds timeout) {
  message->resize(header.message_bytes);
  if (header.message_bytes == 0) return Status::ok();
  const std::string what = "a " + std::string(to_string(header.type)) + " message";
  return read_exact(message->data(), header.message_bytes, timeout, what.c_str(), nullptr);
}

Status RecordReader::read_payload(const RecordHeader& header, std::uint8_t* dst,
                                  std::chrono::milliseconds timeout) {
  if (header.payload_bytes == 0) return Status::ok();
  const std::string what = "a " + std::string(to_string(header.type)) + " payload";
  return read_exact(dst, header.payload_bytes, timeout, what.c_str(), nullptr);
}

Status RecordReader::skip_payload(const RecordHeader& header, std::chrono::milliseconds timeout) {
  std::uint8_t scratch[16384];
  std::size_t left = header.payload_bytes;
  while (left > 0) {
    const std::size_t n = std::min(left, sizeof scratch);
    Status s = read_exact(scratch, n, timeout, "a payload", nullptr);
    if (!s.is_ok()) return s;
    left -= n;
  }
  return Status::ok();
}

Status RecordWriter::write(MessageType type, const std::string& message, const std::uint8_t* payload,
                           std::size_t payload_bytes, std::chrono::milliseconds timeout) {
  if (message.size() > limits_.max_message_bytes)
    return {StatusCode::kInvalidArgument, std::string(to_string(type)) + " message of " +
                                              std::to_string(message.size()) +
                                              " bytes exceeds the limit of " +
                                              std::to_string(limits_.max_message_bytes)};
  if (payload_bytes > limits_.max_chunk_bytes)
    return {StatusCode::kInvalidArgument, std::string(to_string(type)) + " payload of " +
                                              std::to_string(payload_bytes) +
                                              " bytes exceeds the limit of " +
                                              std::to_string(limits_.max_chunk_bytes)};
  RecordHeader h;
  h.type = type;
  h.message_bytes = static_cast<std::uint32_t>(message.size());
  h.payload_bytes = static_cast<std::uint32_t>(payload_bytes);
  std::uint8_t raw[kRecordHeaderBytes];
  encode_record_header(h, raw);
  ConstBuffer bufs[3] = {{raw, sizeof raw}, {message.data(), message.size()}, {payload, payload_bytes}};
  Status s = stream_.write_all(bufs, 3, timeout);
  if (s.is_ok()) bytes_written_ += sizeof raw + message.size() + payload_bytes;
  return s;
}

std::vector<std::uint8_t> encode_record(MessageType type, const std::string& message,
                                        const std::uint8_t* payload, std::size_t payload_bytes) {
  std::vector<std::uint8_t> out(kRecordHeaderBytes + message.size() + payload_bytes);
  RecordHeader h;
  h.type = type;
  h.message_bytes = static_cast<std::uint32_t>(message.size());
  h.payload_bytes = static_cast<std::uint32_t>(payload_bytes);
  encode_record_header(h, out.data());
  if (!message.empty()) std::memcpy(out.data() + kRecordHeaderBytes, message.data(), message.size());
  if (payload_bytes) std::memcpy(out.data() + kRecordHeaderBytes + message.size(), payload, payload_bytes);
  return out;
}

Status decode_record(const std::uint8_t* data, std::size_t size, const FramingLimits& limits,
                     RecordHeader* header, std::string* message) {
  if (size < kRecordHeaderBytes)
    return {StatusCode::kBadFormat, "datagram of " + std::to_string(size) +
                                        " bytes is shorter than a record header (16)"};
  Status s = decode_record_header(data, limits, header);
  if (!s.is_ok()) return s;
  const std::size_t want = kRecordHeaderBytes + header->message_bytes + header->payload_bytes;
  if (want != size)
    return {StatusCode::kBadFormat, "record says " + std::to_string(want) + " bytes, datagram has " +
                                        std::to_string(size)};
  message->assign(reinterpret_cast<const char*>(data) + kRecordHeaderBytes, header->message_bytes);
  return Status::ok();
}

Status FrameAssembler::begin(std::uint64_t total_bytes, std::uint64_t max_frame_bytes) {
  if (active_) return {StatusCode::kBadFormat, "a FRAME began before the previous frame was complete"};
  if (total_bytes > max_frame_bytes)
    return {StatusCode::kBadFormat, "frame of " + std::to_string(total_bytes) +
                                        " bytes exceeds the limit of " + std::to_string(max_frame_bytes)};
  buffer_.resize(static_cast<std::size_t>(total_bytes));
  filled_ = 0;
  active_ = true;
  return Status::ok();
}

Status FrameAssembler::reserve(std::uint32_t n, std::uint8_t** dst) {
  if (!active_) return {StatusCode::kBadFormat, "FRAME_DATA without a FRAME in progress"};
  if (n > remaining())
    return {StatusCode::kBadFormat, "frame data overruns the frame: " + std::to_string(n) +
                                        " bytes with " + std::to_string(remaining()) + " left"};
  *dst = buffer_.data() + filled_;
  return Status::ok();
}

std::vector<std::uint8_t> FrameAssembler::take() {
  std::vector<std::uint8_t> out;
  out.swap(buffer_);
  reset();
  return out;
}

void FrameAssembler::reset() {
  buffer_.clear();
  filled_ = 0;
  active_ = false;
}

}  // namespace depthcue::protocol
