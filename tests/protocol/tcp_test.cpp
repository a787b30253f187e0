#include "depthcue/protocol/tcp.h"

#include <gtest/gtest.h>

#include <cstring>
#include <thread>

#include "depthcue/protocol/framing.h"

namespace depthcue::protocol {
namespace {

using std::chrono::milliseconds;

struct Pair {
  std::unique_ptr<TcpListener> listener;
  std::unique_ptr<TcpStream> client, server;
};

Pair connect_pair() {
  Pair p;
  Status s;
  p.listener = TcpListener::listen({"127.0.0.1", 0}, &s);
  EXPECT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_NE(0, p.listener->local_endpoint().port);
  p.client = TcpStream::connect(p.listener->local_endpoint(), milliseconds(2000), &s);
  EXPECT_TRUE(s.is_ok()) << s.to_string();
  p.server = p.listener->accept(milliseconds(2000), &s);
  EXPECT_TRUE(s.is_ok()) << s.to_string();
  return p;
}

TEST(TcpUri, ParsesAndRefuses) {
  TcpEndpoint e;
  ASSERT_TRUE(parse_tcp_uri("tcp://127.0.0.1:7530", &e).is_ok());
  EXPECT_EQ("127.0.0.1", e.host);
  EXPECT_EQ(7530, e.port);
  ASSERT_TRUE(parse_tcp_uri("tcp://[::1]:80", &e).is_ok());
  EXPECT_EQ("::1", e.host);
  EXPECT_EQ("tcp://[::1]:80", e.uri());
  EXPECT_FALSE(parse_tcp_uri("udp://1.2.3.4:5", &e).is_ok());
  EXPECT_FALSE(parse_tcp_uri("tcp://host", &e).is_ok());
  EXPECT_FALSE(parse_tcp_uri("tcp://:5", &e).is_ok());
  EXPECT_FALSE(parse_tcp_uri("tcp://h:70000", &e).is_ok());
  EXPECT_FALSE(parse_tcp_uri("tcp://h:x1", &e).is_ok());
  EXPECT_FALSE(parse_tcp_uri("tcp://h:0", &e).is_ok());
  EXPECT_TRUE(parse_tcp_uri("tcp://h:0", &e, true).is_ok());
}

TEST(Tcp, RecordsTravelBothWays) {
  Pair p = connect_pair();
  RecordWriter w(*p.client, FramingLimits{});
  std::vector<std::uint8_t> payload(300000);
  for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<std::uint8_t>(i * 7);
  std::thread writer([&] {
    ASSERT_TRUE(w.write(MessageType::kFrame, "header", payload.data(), payload.size(), milliseconds(2000)).is_ok());
  });
  RecordReader r(*p.server, FramingLimits{});
  RecordHeader h;
  bool closed = false;
  ASSERT_TRUE(r.read_header(&h, milliseconds(2000), &closed).is_ok());
  std::string msg;
  ASSERT_TRUE(r.read_message(h, &msg, milliseconds(2000)).is_ok());
  std::vector<std::uint8_t> got(h.payload_bytes);
  ASSERT_TRUE(r.read_payload(h, got.data(), milliseconds(2000)).is_ok());
  writer.join();
  EXPECT_EQ("header", msg);
  EXPECT_EQ(payload, got);
}

TEST(Tcp, ReadTimesOutWhenNothingArrives) {
  Pair p = connect_pair();
  RecordReader r(*p.server, FramingLimits{});
  RecordHeader h;
  bool closed = false;
  EXPECT_EQ(StatusCode::kTimeout, r.read_header(&h, milliseconds(50), &closed).code());
}

TEST(Tcp, PeerCloseIsAnOrderlyEnd) {
  Pair p = connect_pair();
  p.client.reset();
  RecordReader r(*p.server, FramingLimits{});
  RecordHeader h;
  bool closed = false;
  ASSERT_TRUE(r.read_header(&h, milliseconds(2000), &closed).is_ok());
  EXPECT_TRUE(closed);
}

TEST(Tcp, ShutdownWakesABlockedReader) {
  Pair p = connect_pair();
  Status result;
  std::thread t([&] {
    RecordReader r(*p.server, FramingLimits{});
    RecordHeader h;
    bool closed = false;
    result = r.read_header(&h, milliseconds(60000), &closed);
    if (result.is_ok() && closed) result = Status(StatusCode::kIoError, "closed");
  });
  std::this_thread::sleep_for(milliseconds(50));
  p.server->shutdown();
  t.join();  // returns long before the 60 s timeout
  EXPECT_FALSE(result.is_ok());
}

TEST(Tcp, WriterToAPeerThatNeverReadsTimesOut) {
  Pair p = connect_pair();
  p.client->set_receive_buffer(4096);
  std::vector<std::uint8_t> big(1 << 20);
  Status s;
  // Bounded: at most a few tens of MiB can sit in kernel buffers.
  for (int i = 0; i < 256 && s.is_ok(); ++i) {
    ConstBuffer b{big.data(), big.size()};
    s = p.server->write_all(&b, 1, milliseconds(100));
  }
  EXPECT_EQ(StatusCode::kTimeout, s.code());
}

TEST(Tcp, ConnectionRefusedSaysSo) {
  Status s;
  auto l = TcpListener::listen({"127.0.0.1", 0}, &s);
  ASSERT_TRUE(s.is_ok());
  const TcpEndpoint ep = l->local_endpoint();
  l.reset();  // nobody listens there now
  auto c = TcpStream::connect(ep, milliseconds(1000), &s);
  EXPECT_EQ(nullptr, c);
  EXPECT_EQ(StatusCode::kUnavailable, s.code());
  EXPECT_NE(std::string::npos, s.message().find(ep.uri())) << s.message();
}

TEST(Tcp, ListenerShutdownWakesAccept) {
  Status s;
  auto l = TcpListener::listen({"127.0.0.1", 0}, &s);
  ASSERT_TRUE(s.is_ok());
  Status accepted;
  std::thread t([&] { (void)l->accept(milliseconds(60000), &accepted); });
  std::this_thread::sleep_for(milliseconds(50));
  l->shutdown();
  t.join();
  EXPECT_EQ(StatusCode::kAborted, accepted.code());
}

}  // namespace
}  // namespace depthcue::protocol
