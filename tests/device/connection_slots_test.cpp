// ConnectionSlots: the handshake places, the per-peer limit, and slots kept for a role.
#include "depthcue/device/connection_slots.h"

#include <gtest/gtest.h>

#include <vector>

namespace depthcue::device {
namespace {

TEST(ConnectionSlots, PeerAddressDropsThePort) {
  EXPECT_EQ("192.0.2.7", peer_address("192.0.2.7:50312"));
  EXPECT_EQ("::1", peer_address("[::1]:50312"));
  EXPECT_EQ("usb host", peer_address("usb host"));
}

TEST(ConnectionSlots, HandshakesPeersAndTheTotalAreEachBounded) {
  ConnectionSlots slots(SlotLimits{3, 2, 2, {}});
  ConnectionSlots::Ticket a, b, c;
  ASSERT_TRUE(slots.admit("10.0.0.1", &a).is_ok());
  ASSERT_TRUE(slots.admit("10.0.0.1", &b).is_ok());
  Status s = slots.admit("10.0.0.2", &c);  // two in their handshake already
  EXPECT_EQ(StatusCode::kUnavailable, s.code());
  EXPECT_NE(std::string::npos, s.message().find("handshake")) << s.message();
  ASSERT_TRUE(slots.establish(&a, "client").is_ok());
  s = slots.admit("10.0.0.1", &c);  // the peer's two places are taken
  EXPECT_NE(std::string::npos, s.message().find("10.0.0.1")) << s.message();
  ASSERT_TRUE(slots.admit("10.0.0.2", &c).is_ok());
  ASSERT_TRUE(slots.establish(&b, "client").is_ok());
  ASSERT_TRUE(slots.establish(&c, "client").is_ok());
  EXPECT_EQ(3, slots.established());
  ConnectionSlots::Ticket d;
  ASSERT_TRUE(slots.admit("10.0.0.3", &d).is_ok());
  EXPECT_EQ(StatusCode::kUnavailable, slots.establish(&d, "client").code());  // 3 established
  a.release();
  EXPECT_EQ(1, slots.from_peer("10.0.0.1"));
  EXPECT_TRUE(slots.establish(&d, "client").is_ok());
  d.release();
  c.release();
  b.release();
  EXPECT_EQ(0, slots.established());
  EXPECT_EQ(0, slots.handshaking());
  EXPECT_EQ(0, slots.from_peer("10.0.0.1"));
}

TEST(ConnectionSlots, ViewersCannotTakeTheSlotsKeptForInstallers) {
  ConnectionSlots slots(SlotLimits{4, 16, 16, {{"installer", 1}, {"viewer", 1}}});
  std::vector<ConnectionSlots::Ticket> viewers(4);
  int admitted = 0;
  for (auto& v : viewers) {
    ASSERT_TRUE(slots.admit("10.0.0.9", &v).is_ok());
    if (slots.establish(&v, "viewer").is_ok()) ++admitted;
  }
  EXPECT_EQ(3, admitted);  // their own one and the two shared ones
  ConnectionSlots::Ticket installer;
  ASSERT_TRUE(slots.admit("10.0.0.8", &installer).is_ok());
  EXPECT_TRUE(slots.establish(&installer, "installer").is_ok());
  ConnectionSlots::Ticket second_installer;
  ASSERT_TRUE(slots.admit("10.0.0.8", &second_installer).is_ok());
  EXPECT_FALSE(slots.establish(&second_installer, "installer").is_ok());  // all 4 taken
}

}  // namespace
}  // namespace depthcue::device
