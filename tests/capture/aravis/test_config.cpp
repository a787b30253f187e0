// AravisConfig: the --source aravis:... argument and the range checks.
#include <gtest/gtest.h>

#include "depthcue/capture/aravis/config.h"

namespace depthcue::capture {
namespace {

TEST(AravisConfig, ParsesASideBySideCamera) {
  AravisConfig c;
  ASSERT_TRUE(parse_aravis_config("camera=Aravis-Fake-GV01,format=rgb8,width=640,height=480,fps=30", &c).is_ok());
  EXPECT_EQ(c.layout, AravisLayout::kSideBySide);
  EXPECT_EQ(c.camera, "Aravis-Fake-GV01");
  EXPECT_EQ(c.pixel_format, AravisPixelFormat::kRgb8);
  EXPECT_EQ(c.width_px, 640);
  EXPECT_EQ(c.height_px, 480);
  EXPECT_DOUBLE_EQ(c.frame_rate_hz, 30.0);
  EXPECT_EQ(c.packet_size_bytes, 1400);  // defaults stay
  EXPECT_EQ(c.trigger, AravisTrigger::kAuto);
}

TEST(AravisConfig, ParsesAPairWithEveryKey) {
  AravisConfig c;
  const Status st = parse_aravis_config(
      "left=00:11:22:33:44:55,right=192.168.1.20,format=bayer_gr8,width=1280,height=720,fps=25,exposure_us=8000,"
      "gain=3.5,packet_size=8192,packet_socket=off,socket_buffer=4000000,resend=always,trigger=software,"
      "tolerance_us=1500,buffers=12,loss_timeout_ms=2500,reconnect_ms=250,privilege_wait_ms=9000,reconnect=off",
      &c);
  ASSERT_TRUE(st.is_ok()) << st.to_string();
  EXPECT_EQ(c.layout, AravisLayout::kPair);
  EXPECT_EQ(c.left, "00:11:22:33:44:55");  // a MAC address keeps its colons
  EXPECT_EQ(c.right, "192.168.1.20");
  EXPECT_EQ(c.pixel_format, AravisPixelFormat::kBayerGr8);
  EXPECT_DOUBLE_EQ(c.exposure_us, 8000);
  EXPECT_DOUBLE_EQ(c.gain, 3.5);
  EXPECT_EQ(c.packet_size_bytes, 8192);
  EXPECT_EQ(c.packet_socket, AravisPacketSocket::kDisabled);
  EXPECT_EQ(c.socket_buffer_bytes, 4000000);
  EXPECT_EQ(c.packet_resend, AravisPacketResend::kAlways);
  EXPECT_EQ(c.trigger, AravisTrigger::kSoftware);
  EXPECT_EQ(c.pair_tolerance_us, 1500);
  EXPECT_EQ(c.buffers, 12);
  EXPECT_EQ(c.loss_timeout_ms, 2500);
  EXPECT_EQ(c.reconnect_interval_ms, 250);
  EXPECT_EQ(c.privilege_wait_ms, 9000);
  EXPECT_FALSE(c.reconnect);
}

void expect_error(const std::string& text, const std::string& needle) {
  AravisConfig c;
  c.camera = "untouched";
  const Status st = parse_aravis_config(text, &c);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << text;
  EXPECT_NE(st.message().find(needle), std::string::npos) << text << " -> " << st.message();
  EXPECT_EQ(c.camera, "untouched") << "a failed parse leaves the output alone";
}

TEST(AravisConfig, BadArgumentsNameTheKey) {
  expect_error("", "no camera");
  expect_error("format=rgb8", "no camera");
  expect_error("camera=A,left=B,right=C", "not both");
  expect_error("left=A", "aravis.right is empty");
  expect_error("left=A,right=A", "same camera");
  expect_error("camera=A,colour=red", "unknown key 'colour'");
  expect_error("camera=A,width=12x", "width='12x' is not an integer");
  expect_error("camera=A,fps=fast", "fps='fast' is not a number");
  expect_error("camera=A,gain=nan", "gain='nan' is not a number");
  expect_error("camera=A,exposure_us=inf", "exposure_us='inf' is not a number");
  expect_error("camera=A,fps=30 ", "fps='30 ' is not a number");
  expect_error("camera=A,width=99999999999999999999", "is not an integer");
  expect_error("camera=A,format=yuv422", "format='yuv422'");
  expect_error("camera=A,trigger=hardware", "trigger='hardware'");
  expect_error("camera=A,resend=sometimes", "resend='sometimes'");
  expect_error("camera=A,packet_socket=maybe", "packet_socket='maybe'");
  expect_error("camera=A,reconnect=yes", "reconnect='yes'");
  expect_error("camera=A,,width=4", "'' is not key=value");
  expect_error("camera=A,width", "'width' is not key=value");
}

TEST(AravisConfig, RangesAreChecked) {
  expect_error("camera=A,width=8193", "aravis.width_px = 8193 is out of range [0, 8192]");
  expect_error("camera=A,width=5000", "side-by-side");
  expect_error("camera=A,height=-1", "aravis.height_px = -1");
  expect_error("camera=A,fps=1001", "aravis.frame_rate_hz = 1001");
  expect_error("camera=A,exposure_us=-5", "aravis.exposure_us");
  expect_error("camera=A,gain=-2", "aravis.gain = -2");
  expect_error("camera=A,packet_size=100", "aravis.packet_size_bytes = 100 is out of range [220, 16404]");
  expect_error("camera=A,buffers=2", "aravis.buffers = 2");
  expect_error("camera=A,reconnect_ms=10", "aravis.reconnect_interval_ms = 10");
  expect_error("camera=A,tolerance_us=0", "aravis.pair_tolerance_us = 0");
  expect_error("camera=A,format=bayer_rg8,width=641", "must be even for a Bayer format");
  // The pair tolerance must stay below half the frame period: 20 ms at 30 fps is too much.
  expect_error("left=A,right=B,fps=30,tolerance_us=20000", "half the frame period");
  AravisConfig ok;
  EXPECT_TRUE(parse_aravis_config("left=A,right=B,fps=30,tolerance_us=16000", &ok).is_ok());
}

TEST(AravisConfig, ValidateChecksTheLayout) {
  AravisConfig c;
  EXPECT_EQ(validate(c).code(), StatusCode::kInvalidArgument);  // no camera
  c.camera = "X";
  EXPECT_TRUE(validate(c).is_ok());
  c.left = "Y";
  EXPECT_EQ(validate(c).code(), StatusCode::kInvalidArgument);
  AravisConfig p;
  p.layout = AravisLayout::kPair;
  p.left = "L";
  p.right = "R";
  EXPECT_TRUE(validate(p).is_ok());
}

TEST(AravisConfig, KeysOverrideTheDefaultsGiven) {
  AravisConfig defaults;
  defaults.width_px = 1280;
  defaults.height_px = 720;
  defaults.frame_rate_hz = 30;
  defaults.camera = "ignored";  // the cameras always come from the text
  AravisConfig c;
  ASSERT_TRUE(parse_aravis_config("left=L,right=R,width=640,fps=0", defaults, &c).is_ok());
  EXPECT_EQ(c.width_px, 640);
  EXPECT_EQ(c.height_px, 720);
  EXPECT_DOUBLE_EQ(c.frame_rate_hz, 0.0);  // 0: the camera's own rate
  EXPECT_EQ(c.layout, AravisLayout::kPair);
  EXPECT_TRUE(c.camera.empty());
}

TEST(AravisConfig, NamesRoundTrip) {
  for (auto f : {AravisPixelFormat::kCurrent, AravisPixelFormat::kMono8, AravisPixelFormat::kRgb8,
                 AravisPixelFormat::kBayerRg8, AravisPixelFormat::kBayerGr8, AravisPixelFormat::kBayerGb8,
                 AravisPixelFormat::kBayerBg8}) {
    AravisConfig c;
    ASSERT_TRUE(parse_aravis_config(std::string("camera=A,format=") + to_string(f), &c).is_ok()) << to_string(f);
    EXPECT_EQ(c.pixel_format, f);
  }
  EXPECT_STREQ(to_string(AravisTrigger::kFreeRun), "free");
  EXPECT_STREQ(to_string(AravisPacketResend::kNever), "never");
  EXPECT_STREQ(to_string(AravisPacketSocket::kDisabled), "off");
  EXPECT_STREQ(to_string(AravisLayout::kPair), "pair");
}

}  // namespace
}  // namespace depthcue::capture

// Camera selection (the discovery list is made up here; the loopback tests find real ones).
#include "camera_connection.h"

namespace depthcue::capture {
namespace {

using detail::DiscoveredCamera;

std::vector<DiscoveredCamera> cameras() {
  return {{"Basler-21234567", "21234567", "192.168.10.11", "00:30:53:aa:bb:cc", "Basler", "acA1920", "GigEVision"},
          {"FLIR-21234567", "21234567", "192.168.10.12", "00:11:1c:01:02:03", "FLIR", "BFS", "GigEVision"},
          {"Aravis-Fake-GV01", "GV01", "127.0.0.1", "00:00:00:00:00:00", "Aravis", "Fake", "GigEVision"}};
}

TEST(CameraSelection, ById_Serial_Address_OrMac) {
  std::string id;
  ASSERT_TRUE(detail::resolve_camera("FLIR-21234567", cameras(), &id).is_ok());
  EXPECT_EQ(id, "FLIR-21234567");
  ASSERT_TRUE(detail::resolve_camera("GV01", cameras(), &id).is_ok());
  EXPECT_EQ(id, "Aravis-Fake-GV01");
  ASSERT_TRUE(detail::resolve_camera("192.168.10.11", cameras(), &id).is_ok());
  EXPECT_EQ(id, "Basler-21234567");
  ASSERT_TRUE(detail::resolve_camera("00:30:53:AA:BB:CC", cameras(), &id).is_ok());  // any case
  EXPECT_EQ(id, "Basler-21234567");
}

TEST(CameraSelection, ASerialTwoVendorsShareIsAmbiguous) {
  std::string id = "untouched";
  const Status st = detail::resolve_camera("21234567", cameras(), &id);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("matches 2 cameras"), std::string::npos) << st.message();
  EXPECT_EQ(id, "untouched");
}

TEST(CameraSelection, UnknownNamesListWhatWasFound) {
  std::string id;
  Status st = detail::resolve_camera("GV02", cameras(), &id);
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_NE(st.message().find("'GV02' not found"), std::string::npos);
  EXPECT_NE(st.message().find("Aravis-Fake-GV01 (serial GV01, 127.0.0.1)"), std::string::npos) << st.message();
  st = detail::resolve_camera("GV02", {}, &id);
  EXPECT_NE(st.message().find("no camera"), std::string::npos) << st.message();
  // An IPv4 address that discovery did not answer (another subnet) is asked directly.
  ASSERT_TRUE(detail::resolve_camera("10.1.2.3", cameras(), &id).is_ok());
  EXPECT_EQ(id, "10.1.2.3");
  EXPECT_EQ(detail::resolve_camera("10.1.2.300", cameras(), &id).code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace depthcue::capture
