// SocketCAN backend (firmware/drivers/can/socketcan_bus.*). The development machines' kernel has no
// SocketCAN (socket(AF_CAN) fails with EAFNOSUPPORT): there the error path is tested and the
// loopback test skips with that reason; where AF_CAN and vcan0 exist the loopback test runs.

#include <net/if.h>

#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "drivers/can/socketcan_bus.hpp"

namespace flexarm::can {
namespace {

TEST(SocketCan, OpenFailsWithAClearErrorWithoutAfCan) {
  std::string reason;
  if (socketcan_available(reason)) GTEST_SKIP() << "this kernel has SocketCAN: the no-AF_CAN error path is not reachable";
  SocketCanBus bus;
  std::string err;
  EXPECT_FALSE(bus.open(SocketCanConfig{}, err));
  EXPECT_FALSE(bus.is_open());
  EXPECT_NE(err.find("SocketCAN is not available"), std::string::npos) << err;
  EXPECT_EQ(err, reason);
  EXPECT_NE(reason.find("EAFNOSUPPORT"), std::string::npos) << reason;  // errno 97 on this kernel
  CanFrame f;
  EXPECT_FALSE(bus.send(f));
  EXPECT_EQ(bus.recv(f, 0), RecvStatus::kError);
}

TEST(SocketCan, VcanLoopbackOfClassicalAndFdFrames) {
  std::string reason;
  if (!socketcan_available(reason)) GTEST_SKIP() << reason;
  if (if_nametoindex("vcan0") == 0)
    GTEST_SKIP() << "no vcan0 (ip link add dev vcan0 type vcan && ip link set vcan0 mtu 72 up)";
  SocketCanBus a, b;
  std::string err;
  ASSERT_TRUE(a.open(SocketCanConfig{}, err)) << err;
  ASSERT_TRUE(b.open(SocketCanConfig{}, err)) << err;
  CanFrame f;
  f.id = 0x182;
  f.fd = true;
  f.brs = true;
  f.len = 12;
  for (int i = 0; i < 12; ++i) f.data[i] = static_cast<std::uint8_t>(i + 1);
  ASSERT_TRUE(a.send(f)) << a.last_error();
  CanFrame g;
  ASSERT_EQ(b.recv(g, 1'000'000), RecvStatus::kFrame) << b.last_error();
  EXPECT_EQ(g.id, 0x182u);
  EXPECT_TRUE(g.fd && g.brs);
  ASSERT_EQ(g.len, 12);
  EXPECT_EQ(std::memcmp(g.data, f.data, 12), 0);
  f.fd = false;
  f.brs = false;
  f.len = 8;
  f.id = 0x080;
  ASSERT_TRUE(a.send(f)) << a.last_error();
  ASSERT_EQ(b.recv(g, 1'000'000), RecvStatus::kFrame);
  EXPECT_FALSE(g.fd);
  EXPECT_EQ(g.len, 8);
  EXPECT_EQ(a.recv(g, 10'000), RecvStatus::kTimeout);  // no own frames by default
}

}  // namespace
}  // namespace flexarm::can
