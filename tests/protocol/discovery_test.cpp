#include "depthcue/protocol/discovery.h"

#include "depthcue/protocol/adapter.h"
#include "depthcue/protocol/framing.h"
#include "depthcue/protocol/version.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

namespace depthcue::protocol {
namespace {

using std::chrono::milliseconds;

DeviceIdentity identity() {
  DeviceIdentity id;
  id.model = "depthcue-test";
  id.serial = "SN-1";
  id.firmware_version = "9.9";
  id.name = "bench";
  return id;
}

TEST(Discovery, AProbeToLoopbackFindsTheDevice) {
  Status s;
  auto r = DiscoveryResponder::start("127.0.0.1", 0, identity(), "127.0.0.1", 4567, &s);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  std::vector<DiscoveredDevice> found;
  ASSERT_TRUE(discover({"127.0.0.1:" + std::to_string(r->port())}, 0, milliseconds(500), &found).is_ok());
  ASSERT_EQ(1u, found.size());
  EXPECT_EQ("tcp://127.0.0.1:4567", found[0].control_uri);
  EXPECT_EQ("depthcue-test", found[0].identity.model);
  EXPECT_EQ("bench", found[0].identity.name);
  // Not told to whoever asks on the network.
  EXPECT_EQ("", found[0].identity.serial);
  EXPECT_EQ("", found[0].identity.firmware_version);
  EXPECT_EQ(1u, found[0].protocol_major);
  EXPECT_EQ(1u, r->probes_answered());
}

TEST(Discovery, AWildcardControlHostBecomesTheReplyAddress) {
  Status s;
  auto r = DiscoveryResponder::start("127.0.0.1", 0, identity(), "0.0.0.0", 4567, &s);
  ASSERT_TRUE(s.is_ok());
  std::vector<DiscoveredDevice> found;
  ASSERT_TRUE(discover({"127.0.0.1:" + std::to_string(r->port())}, 0, milliseconds(500), &found).is_ok());
  ASSERT_EQ(1u, found.size());
  EXPECT_EQ("tcp://127.0.0.1:4567", found[0].control_uri);
}

TEST(Discovery, GarbageDatagramsAreIgnored) {
  Status s;
  auto r = DiscoveryResponder::start("127.0.0.1", 0, identity(), "127.0.0.1", 1, &s);
  ASSERT_TRUE(s.is_ok());
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(r->port());
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const char junk[] = "DCUE\x01\x63 not a record";
  ::sendto(fd, junk, sizeof junk, 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
  ::close(fd);
  std::vector<DiscoveredDevice> found;
  ASSERT_TRUE(discover({"127.0.0.1:" + std::to_string(r->port())}, 0, milliseconds(500), &found).is_ok());
  EXPECT_EQ(1u, found.size());
}

TEST(Discovery, NothingThereIsAnEmptyList) {
  // Bind a port and free it, so nothing answers there.
  Status s;
  std::uint16_t port = 0;
  {
    auto r = DiscoveryResponder::start("127.0.0.1", 0, identity(), "127.0.0.1", 1, &s);
    ASSERT_TRUE(s.is_ok());
    port = r->port();
  }
  std::vector<DiscoveredDevice> found;
  ASSERT_TRUE(discover({"127.0.0.1:" + std::to_string(port)}, 0, milliseconds(200), &found).is_ok());
  EXPECT_TRUE(found.empty());
  EXPECT_EQ(StatusCode::kInvalidArgument, discover({"127.0.0.1:x"}, 0, milliseconds(10), &found).code());
}

// Sends one probe from a socket of its own and collects the replies' sizes.
struct Prober {
  int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ~Prober() { ::close(fd); }
  void send(std::uint16_t port, std::uint32_t major, std::size_t pad_to) {
    v1::DiscoveryProbe p;
    p.set_protocol_major(major);
    p.set_nonce(42);
    if (pad_to > 0) p.set_padding(std::string(pad_to, '\0'));
    const auto rec = encode_record(MessageType::kDiscoveryProbe, p.SerializeAsString());
    sent_bytes = rec.size();
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(port);
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::sendto(fd, rec.data(), rec.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
  }
  // Replies until `quiet` passes without one.
  std::vector<std::string> replies(milliseconds quiet = milliseconds(300)) {
    std::vector<std::string> out;
    for (;;) {
      pollfd pfd{fd, POLLIN, 0};
      if (::poll(&pfd, 1, static_cast<int>(quiet.count())) <= 0) return out;
      char buf[8192];
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n > 0) out.emplace_back(buf, static_cast<std::size_t>(n));
    }
  }
  std::size_t sent_bytes = 0;
};

TEST(Discovery, SmallProbesAndOtherMajorsGetNoReplyAndNoReplyOutgrowsItsProbe) {
  Status s;
  auto r = DiscoveryResponder::start("127.0.0.1", 0, identity(), "127.0.0.1", 4567, &s);
  ASSERT_TRUE(s.is_ok());
  {
    Prober p;
    p.send(r->port(), kProtocolMajor, 0);  // an unpadded probe: ~30 bytes
    EXPECT_LT(p.sent_bytes, kMinProbeBytes);
    EXPECT_TRUE(p.replies().empty());
  }
  {
    Prober p;
    p.send(r->port(), kProtocolMajor + 1, 300);
    EXPECT_TRUE(p.replies().empty());
  }
  Prober p;
  p.send(r->port(), kProtocolMajor, 300);
  const auto got = p.replies();
  ASSERT_EQ(1u, got.size());
  EXPECT_LE(got[0].size(), p.sent_bytes);
  EXPECT_EQ(std::string::npos, got[0].find("SN-1"));  // the serial number
  EXPECT_EQ(std::string::npos, got[0].find("9.9"));   // the firmware version
  EXPECT_EQ(2u, r->probes_ignored());
}

TEST(Discovery, RepliesAreRateLimitedPerSender) {
  DiscoveryLimits limits;
  limits.per_sender_burst = 3;
  limits.per_sender_per_s = 0.001;  // no refill within the test
  Status s;
  auto r = DiscoveryResponder::start("127.0.0.1", 0, identity(), "127.0.0.1", 4567, &s, limits);
  ASSERT_TRUE(s.is_ok());
  Prober p;
  for (int i = 0; i < 10; ++i) p.send(r->port(), kProtocolMajor, 300);
  EXPECT_EQ(3u, p.replies().size());
  EXPECT_EQ(3u, r->probes_answered());
  EXPECT_EQ(7u, r->probes_ignored());
}

}  // namespace
}  // namespace depthcue::protocol
