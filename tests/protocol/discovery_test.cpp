#include "depthcue/protocol/discovery.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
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
  EXPECT_EQ("SN-1", found[0].identity.serial);
  EXPECT_EQ("depthcue-test", found[0].identity.model);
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

}  // namespace
}  // namespace depthcue::protocol
