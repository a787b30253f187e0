#include "depthcue/protocol/tcp.h"

#include <gtest/gtest.h>

#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <fstream>
#include <string>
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

// True once thread `tid` of this process sleeps in a system call that waits on a
// file descriptor (read, recv*, poll, select, epoll): blocked, not merely started.
// Polls /proc/self/task/<tid>/syscall; false if it never gets there (a bound against
// a hang, not a timing claim).
bool blocked_on_a_descriptor(pid_t tid) {
  // aarch64 has only the p- and _pwait forms (no poll, select, epoll_wait).
  const long waits[] = {SYS_read, SYS_recvfrom, SYS_recvmsg, SYS_ppoll, SYS_pselect6, SYS_epoll_pwait,
#ifdef SYS_poll
                        SYS_poll,
#endif
#ifdef SYS_select
                        SYS_select,
#endif
#ifdef SYS_epoll_wait
                        SYS_epoll_wait,
#endif
  };
  for (int i = 0; i < 20000; ++i) {
    std::ifstream f("/proc/self/task/" + std::to_string(tid) + "/syscall");
    long nr = -1;
    if (f >> nr)
      for (long w : waits)
        if (nr == w) return true;
    std::this_thread::sleep_for(milliseconds(1));
  }
  return false;
}

TEST(Tcp, ShutdownWakesABlockedReader) {
  Pair p = connect_pair();
  std::atomic<pid_t> tid{0};
  Status result;
  bool closed = false;
  std::thread t([&] {
    tid = static_cast<pid_t>(::syscall(SYS_gettid));
    RecordReader r(*p.server, FramingLimits{});
    RecordHeader h;
    result = r.read_header(&h, milliseconds(60000), &closed);
  });
  while (tid.load() == 0) std::this_thread::yield();
  // Shut down only once the reader waits in the kernel: a shutdown before the read
  // began would pass without waking anything.
  const bool blocked = blocked_on_a_descriptor(tid.load());
  p.server->shutdown();
  t.join();
  ASSERT_TRUE(blocked) << "the reader never blocked on its socket";
  // Woken by the shutdown: the end of the stream (or an error), never the read's own
  // 60 s timeout, which is how a shutdown that does not wake the reader ends.
  EXPECT_NE(StatusCode::kTimeout, result.code()) << result.to_string();
  EXPECT_TRUE(closed || !result.is_ok()) << result.to_string();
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

// What the device's close and the SDK's writer rely on: once the peer's kernel has
// acknowledged the bytes and the half close (peer_has_everything, without the peer
// reading anything), the sender may close; the peer's later writes then meet a
// reset and fail, and what had arrived before is still read, then the end.
TEST(Tcp, WhatArrivedBeforeAResetIsStillReadAfterTheWriteFails) {
  Pair p = connect_pair();
  const std::string bye = "goodbye: stopping";
  ConstBuffer b{bye.data(), bye.size()};
  ASSERT_TRUE(p.server->write_all(&b, 1, milliseconds(2000)).is_ok());
  ASSERT_TRUE(p.server->shutdown_write());
  bool acknowledged = false;
  for (int i = 0; i < 5000 && !acknowledged; ++i) {  // a bound against a hang, not a timing claim
    acknowledged = p.server->peer_has_everything();
    if (!acknowledged) std::this_thread::sleep_for(milliseconds(1));
  }
  ASSERT_TRUE(acknowledged) << "the client's kernel never acknowledged the bytes and the FIN";
  p.server.reset();  // closed: the client's next bytes draw a reset

  EXPECT_TRUE(p.client->reader_sees_write_errors());
  Status w;
  const char x = 'x';
  for (int i = 0; i < 5000 && w.is_ok(); ++i) {  // the first write goes out, a later one fails
    ConstBuffer one{&x, 1};
    w = p.client->write_all(&one, 1, milliseconds(1000));
    if (w.is_ok()) std::this_thread::sleep_for(milliseconds(1));
  }
  ASSERT_EQ(StatusCode::kIoError, w.code()) << w.to_string();

  std::string got;
  Status r;
  for (;;) {
    char buf[64];
    std::size_t n = 0;
    r = p.client->read_some(buf, sizeof buf, milliseconds(5000), &n);
    if (!r.is_ok() || n == 0) break;
    got.append(buf, n);
  }
  EXPECT_EQ(bye, got);
  EXPECT_NE(StatusCode::kTimeout, r.code()) << "the reader did not see the end: " << r.to_string();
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
