#include "raw_client.h"

#include <sys/socket.h>

#include <memory>
#include <thread>
#include <vector>

#include "depthcue/protocol/adapter.h"
#include "depthcue/protocol/framing.h"
#include "depthcue/protocol/tcp.h"
#include "depthcue/protocol/version.h"

namespace depthcue::soak {
namespace {

using std::chrono::milliseconds;

struct Conn {
  std::unique_ptr<protocol::TcpStream> stream;
  std::unique_ptr<protocol::RecordReader> reader;
  std::unique_ptr<protocol::RecordWriter> writer;
};

Status open(const std::string& uri, int receive_buffer, Conn* c) {
  protocol::TcpEndpoint ep;
  if (Status s = protocol::parse_tcp_uri(uri, &ep); !s.is_ok()) return s;
  Status s;
  c->stream = protocol::TcpStream::connect(ep, milliseconds(2000), &s);
  if (!c->stream) return s;
  if (receive_buffer > 0) c->stream->set_receive_buffer(receive_buffer);
  c->reader = std::make_unique<protocol::RecordReader>(*c->stream, protocol::FramingLimits{});
  c->writer = std::make_unique<protocol::RecordWriter>(*c->stream, protocol::FramingLimits{});
  return Status::ok();
}

// Reads records until one of `type` (skipping the others).
Status read_until(Conn& c, protocol::MessageType type, std::string* message, milliseconds timeout) {
  for (int i = 0; i < 10000; ++i) {
    protocol::RecordHeader h;
    bool closed = false;
    Status s = c.reader->read_header(&h, timeout, &closed);
    if (!s.is_ok()) return s;
    if (closed) return {StatusCode::kIoError, "the device closed the connection"};
    std::string m;
    if (s = c.reader->read_message(h, &m, timeout); !s.is_ok()) return s;
    std::vector<std::uint8_t> payload(h.payload_bytes);
    if (s = c.reader->read_payload(h, payload.data(), timeout); !s.is_ok()) return s;
    if (h.type == type) {
      *message = std::move(m);
      return Status::ok();
    }
  }
  return {StatusCode::kTimeout, std::string("no ") + protocol::to_string(type)};
}

Status hello_and_subscribe(Conn& c) {
  depthcue::v1::Hello h;
  h.set_protocol_major(protocol::kProtocolMajor);
  h.set_protocol_minor(protocol::kProtocolMinor);
  h.set_client_name("depthcue-soak raw client");
  Status s = c.writer->write(protocol::MessageType::kHello, h.SerializeAsString(), nullptr, 0, milliseconds(2000));
  if (!s.is_ok()) return s;
  std::string m;
  if (s = read_until(c, protocol::MessageType::kHelloReply, &m, milliseconds(5000)); !s.is_ok()) return s;
  depthcue::v1::Request r;
  r.set_request_id(1);
  r.mutable_subscribe()->set_stream(protocol::to_proto(protocol::StreamKind::kEnhanced));
  r.mutable_subscribe()->set_codec(protocol::to_proto(protocol::Codec::kRaw));
  r.mutable_subscribe()->set_queue_depth(1);
  s = c.writer->write(protocol::MessageType::kRequest, r.SerializeAsString(), nullptr, 0, milliseconds(2000));
  if (!s.is_ok()) return s;
  if (s = read_until(c, protocol::MessageType::kResponse, &m, milliseconds(5000)); !s.is_ok()) return s;
  depthcue::v1::Response resp;
  if (!resp.ParseFromString(m)) return {StatusCode::kBadFormat, "the subscribe response does not parse"};
  return Status::ok();
}

}  // namespace

const char* to_string(RawBehaviour b) {
  switch (b) {
    case RawBehaviour::kStallReading: return "stall_reading";
    case RawBehaviour::kHalfHeader: return "half_header";
    case RawBehaviour::kGarbage: return "garbage";
    case RawBehaviour::kResetMidFrame: return "reset_mid_frame";
    case RawBehaviour::kNoHello: return "no_hello";
  }
  return "?";
}

Status run_raw_client(const std::string& uri, RawBehaviour behaviour, milliseconds hold, std::mt19937& rng) {
  Conn c;
  // A small receive buffer for the one that stops reading: the device's writes
  // block after a few kilobytes instead of a few megabytes.
  Status s = open(uri, behaviour == RawBehaviour::kStallReading ? 4096 : 0, &c);
  if (!s.is_ok()) return s;
  switch (behaviour) {
    case RawBehaviour::kStallReading:
      if (s = hello_and_subscribe(c); !s.is_ok()) return s;
      std::this_thread::sleep_for(hold);
      return Status::ok();
    case RawBehaviour::kHalfHeader: {
      protocol::RecordHeader h;
      h.type = protocol::MessageType::kHello;
      h.message_bytes = 8;
      std::uint8_t bytes[protocol::kRecordHeaderBytes];
      protocol::encode_record_header(h, bytes);
      const protocol::ConstBuffer b{bytes, 7};
      if (s = c.stream->write_all(&b, 1, milliseconds(2000)); !s.is_ok()) return s;
      std::this_thread::sleep_for(hold);
      return Status::ok();
    }
    case RawBehaviour::kGarbage: {
      std::vector<std::uint8_t> junk(64 + rng() % 512);
      for (auto& x : junk) x = static_cast<std::uint8_t>(rng());
      const protocol::ConstBuffer b{junk.data(), junk.size()};
      if (s = c.stream->write_all(&b, 1, milliseconds(2000)); !s.is_ok()) return s;
      // The device must close it (the magic is wrong); drain until it does.
      const auto end = std::chrono::steady_clock::now() + hold;
      std::uint8_t buf[4096];
      while (std::chrono::steady_clock::now() < end) {
        std::size_t got = 0;
        s = c.stream->read_some(buf, sizeof buf, milliseconds(100), &got);
        if ((s.is_ok() && got == 0) || s.code() == StatusCode::kIoError) return Status::ok();
      }
      return {StatusCode::kTimeout, "the device kept a connection that sent garbage open"};
    }
    case RawBehaviour::kResetMidFrame: {
      if (s = hello_and_subscribe(c); !s.is_ok()) return s;
      // Into a frame: its FRAME record's header and a little of what follows.
      std::string m;
      for (int i = 0; i < 1000; ++i) {
        protocol::RecordHeader h;
        bool closed = false;
        if (s = c.reader->read_header(&h, milliseconds(5000), &closed); !s.is_ok()) return s;
        if (closed) return {StatusCode::kIoError, "the device closed the connection"};
        if (h.type == protocol::MessageType::kFrame) break;
        if (s = c.reader->read_message(h, &m, milliseconds(5000)); !s.is_ok()) return s;
        std::vector<std::uint8_t> payload(h.payload_bytes);
        if (s = c.reader->read_payload(h, payload.data(), milliseconds(5000)); !s.is_ok()) return s;
      }
      linger l{1, 0};  // close() sends RST
      ::setsockopt(c.stream->fd(), SOL_SOCKET, SO_LINGER, &l, sizeof l);
      return Status::ok();
    }
    case RawBehaviour::kNoHello:
      return Status::ok();
  }
  return Status::ok();
}

}  // namespace depthcue::soak
