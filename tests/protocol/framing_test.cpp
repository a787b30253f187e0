#include "depthcue/protocol/framing.h"

#include <gtest/gtest.h>

#include <cstring>

#include "memory_stream.h"

namespace depthcue::protocol {
namespace {

using testing::MemoryStream;
using std::chrono::milliseconds;

std::vector<std::uint8_t> header_bytes(std::uint8_t type, std::uint32_t msg, std::uint32_t payload) {
  RecordHeader h;
  h.type = static_cast<MessageType>(type);
  h.message_bytes = msg;
  h.payload_bytes = payload;
  std::vector<std::uint8_t> out(kRecordHeaderBytes);
  encode_record_header(h, out.data());
  return out;
}

TEST(Framing, HeaderLayoutIsLittleEndianWithMagic) {
  const auto b = header_bytes(6, 0x01020304, 0x0a0b0c0d);
  EXPECT_EQ(0, std::memcmp(b.data(), "DCUE", 4));
  EXPECT_EQ(1, b[4]);  // framing version
  EXPECT_EQ(6, b[5]);  // FRAME
  EXPECT_EQ(0, b[6]);
  EXPECT_EQ(0, b[7]);
  EXPECT_EQ(0x04, b[8]);
  EXPECT_EQ(0x01, b[11]);
  EXPECT_EQ(0x0d, b[12]);
  EXPECT_EQ(0x0a, b[15]);
}

TEST(Framing, HeaderRoundTrip) {
  FramingLimits lim;
  const auto b = header_bytes(4, 1234, 0);
  RecordHeader h;
  ASSERT_TRUE(decode_record_header(b.data(), lim, &h).is_ok());
  EXPECT_EQ(MessageType::kResponse, h.type);
  EXPECT_EQ(1234u, h.message_bytes);
  EXPECT_EQ(0u, h.payload_bytes);
}

TEST(Framing, RefusesBadMagicVersionTypeAndFlags) {
  FramingLimits lim;
  RecordHeader h;
  auto b = header_bytes(3, 10, 0);
  b[0] = 'X';
  Status s = decode_record_header(b.data(), lim, &h);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_NE(std::string::npos, s.message().find("magic")) << s.message();

  b = header_bytes(3, 10, 0);
  b[4] = 2;
  s = decode_record_header(b.data(), lim, &h);
  EXPECT_NE(std::string::npos, s.message().find("framing version 2")) << s.message();

  b = header_bytes(42, 10, 0);
  s = decode_record_header(b.data(), lim, &h);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_NE(std::string::npos, s.message().find("unknown message type 42")) << s.message();

  b = header_bytes(0, 10, 0);
  EXPECT_FALSE(decode_record_header(b.data(), lim, &h).is_ok());

  b = header_bytes(3, 10, 0);
  b[6] = 1;
  s = decode_record_header(b.data(), lim, &h);
  EXPECT_NE(std::string::npos, s.message().find("reserved")) << s.message();
}

TEST(Framing, EnforcesHardSizeLimits) {
  FramingLimits lim;
  lim.max_message_bytes = 1000;
  lim.max_chunk_bytes = 5000;
  RecordHeader h;
  EXPECT_TRUE(decode_record_header(header_bytes(3, 1000, 0).data(), lim, &h).is_ok());
  Status s = decode_record_header(header_bytes(3, 1001, 0).data(), lim, &h);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_NE(std::string::npos, s.message().find("exceeds the limit of 1000")) << s.message();
  // The largest length prefix a peer can write.
  s = decode_record_header(header_bytes(3, 0xffffffffu, 0).data(), lim, &h);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_TRUE(decode_record_header(header_bytes(6, 10, 5000).data(), lim, &h).is_ok());
  s = decode_record_header(header_bytes(7, 0, 5001).data(), lim, &h);
  EXPECT_NE(std::string::npos, s.message().find("payload length 5001")) << s.message();
  // Only frames carry payloads; FRAME_DATA carries no message.
  s = decode_record_header(header_bytes(4, 10, 1).data(), lim, &h);
  EXPECT_NE(std::string::npos, s.message().find("carry no payload")) << s.message();
  s = decode_record_header(header_bytes(7, 1, 1).data(), lim, &h);
  EXPECT_NE(std::string::npos, s.message().find("no message")) << s.message();
}

TEST(Framing, WriterRefusesRecordsBeyondTheLimits) {
  MemoryStream ms({});
  FramingLimits lim;
  lim.max_message_bytes = 8;
  lim.max_chunk_bytes = 8;
  RecordWriter w(ms, lim);
  std::uint8_t payload[9] = {};
  EXPECT_EQ(StatusCode::kInvalidArgument, w.write(MessageType::kRequest, std::string(9, 'x'), nullptr, 0, milliseconds(10)).code());
  EXPECT_EQ(StatusCode::kInvalidArgument, w.write(MessageType::kFrame, "", payload, 9, milliseconds(10)).code());
  EXPECT_TRUE(ms.out.empty());
}

TEST(Framing, ReaderReassemblesRecordsFromSmallReads) {
  MemoryStream src({});
  RecordWriter w(src, FramingLimits{});
  const std::uint8_t payload[5] = {1, 2, 3, 4, 5};
  ASSERT_TRUE(w.write(MessageType::kRequest, "hello", nullptr, 0, milliseconds(10)).is_ok());
  ASSERT_TRUE(w.write(MessageType::kFrame, "hdr", payload, 5, milliseconds(10)).is_ok());
  EXPECT_EQ(src.out.size(), w.bytes_written());

  MemoryStream in(src.out, 3);
  RecordReader r(in, FramingLimits{});
  RecordHeader h;
  bool closed = false;
  ASSERT_TRUE(r.read_header(&h, milliseconds(10), &closed).is_ok());
  ASSERT_FALSE(closed);
  std::string msg;
  ASSERT_TRUE(r.read_message(h, &msg, milliseconds(10)).is_ok());
  EXPECT_EQ("hello", msg);
  ASSERT_TRUE(r.read_header(&h, milliseconds(10), &closed).is_ok());
  EXPECT_EQ(MessageType::kFrame, h.type);
  ASSERT_TRUE(r.read_message(h, &msg, milliseconds(10)).is_ok());
  EXPECT_EQ("hdr", msg);
  std::uint8_t got[5] = {};
  ASSERT_TRUE(r.read_payload(h, got, milliseconds(10)).is_ok());
  EXPECT_EQ(0, std::memcmp(got, payload, 5));
  ASSERT_TRUE(r.read_header(&h, milliseconds(10), &closed).is_ok());
  EXPECT_TRUE(closed);  // orderly end at a record boundary
}

TEST(Framing, TruncatedRecordsAreErrorsThatSayHowMuchArrived) {
  auto rec = encode_record(MessageType::kRequest, std::string(100, 'x'));
  // Cut inside the header.
  {
    MemoryStream in(std::vector<std::uint8_t>(rec.begin(), rec.begin() + 7));
    RecordReader r(in, FramingLimits{});
    RecordHeader h;
    bool closed = false;
    Status s = r.read_header(&h, milliseconds(10), &closed);
    EXPECT_EQ(StatusCode::kIoError, s.code());
    EXPECT_NE(std::string::npos, s.message().find("7 of 16")) << s.message();
  }
  // Cut inside the message.
  {
    MemoryStream in(std::vector<std::uint8_t>(rec.begin(), rec.begin() + 16 + 50));
    RecordReader r(in, FramingLimits{});
    RecordHeader h;
    bool closed = false;
    ASSERT_TRUE(r.read_header(&h, milliseconds(10), &closed).is_ok());
    std::string msg;
    Status s = r.read_message(h, &msg, milliseconds(10));
    EXPECT_EQ(StatusCode::kIoError, s.code());
    EXPECT_NE(std::string::npos, s.message().find("50 of 100")) << s.message();
    EXPECT_NE(std::string::npos, s.message().find("REQUEST")) << s.message();
  }
}

TEST(Framing, DatagramRecordsMustAddUpExactly) {
  FramingLimits lim;
  auto rec = encode_record(MessageType::kDiscoveryProbe, "abc");
  RecordHeader h;
  std::string msg;
  ASSERT_TRUE(decode_record(rec.data(), rec.size(), lim, &h, &msg).is_ok());
  EXPECT_EQ("abc", msg);
  EXPECT_EQ(StatusCode::kBadFormat, decode_record(rec.data(), rec.size() - 1, lim, &h, &msg).code());
  rec.push_back(0);
  EXPECT_EQ(StatusCode::kBadFormat, decode_record(rec.data(), rec.size(), lim, &h, &msg).code());
  EXPECT_EQ(StatusCode::kBadFormat, decode_record(rec.data(), 5, lim, &h, &msg).code());
}

TEST(Framing, FrameAssemblerChecksOrderAndSizes) {
  FrameAssembler a;
  std::uint8_t* dst = nullptr;
  EXPECT_EQ(StatusCode::kBadFormat, a.reserve(1, &dst).code());  // data without a frame
  EXPECT_EQ(StatusCode::kBadFormat, a.begin(101, 100).code());   // over the frame limit
  ASSERT_TRUE(a.begin(10, 100).is_ok());
  EXPECT_EQ(StatusCode::kBadFormat, a.begin(10, 100).code());    // a frame inside a frame
  ASSERT_TRUE(a.reserve(6, &dst).is_ok());
  std::memset(dst, 7, 6);
  a.commit(6);
  EXPECT_FALSE(a.complete());
  EXPECT_EQ(StatusCode::kBadFormat, a.reserve(5, &dst).code());  // overrun
  ASSERT_TRUE(a.reserve(4, &dst).is_ok());
  std::memset(dst, 9, 4);
  a.commit(4);
  ASSERT_TRUE(a.complete());
  const auto payload = a.take();
  ASSERT_EQ(10u, payload.size());
  EXPECT_EQ(7, payload[0]);
  EXPECT_EQ(9, payload[9]);
  EXPECT_FALSE(a.in_progress());
  EXPECT_TRUE(a.begin(0, 100).is_ok());
  EXPECT_TRUE(a.complete());  // an empty frame is complete at once
}

}  // namespace
}  // namespace depthcue::protocol
