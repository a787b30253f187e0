// The host SDK (C++ and the C ABI) and the GStreamer plugin in one process, as in
// a display application that configures the camera through the SDK and shows its
// picture through depthcuesrc. protobuf registers the protocol's schema once per
// process: when the plugin carried its own copy of the generated code, loading
// it beside the SDK aborted the process ("File already exists in database").
// Both now use libdepthcue_host.so, the one object that carries the schema.
//
// This program links the SDK and the C ABI (libdepthcue_host.so,
// libdepthcue_host_c.so); the device library only for the test helpers' headers.
#include <gst/app/gstappsink.h>
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <string>

#include "depthcue/host/depthcue_c.h"
#include "depthcue/host/device.h"
#include "depthcue/version.h"
#include "process.h"

namespace depthcue::testing {
namespace {

// A connection's statistics entry by client name (nullptr: none).
const protocol::ConnectionStatistics* connection_named(const protocol::Statistics& s, const std::string& name) {
  for (const auto& c : s.connections)
    if (c.client_name == name) return &c;
  return nullptr;
}

TEST(SdkAndPlugin, AnApplicationThatLinksTheSdkLoadsThePluginAndBothStream) {
  TempDir dir;
  Daemon camera;
  ASSERT_TRUE(camera.start(DEPTHCUED_PATH, dir, {"--config-dir", dir.file("cfg")})) << camera.log();

  // The SDK first: its library registers the schema.
  host::ConnectOptions co;
  co.client_name = "sdk-beside-plugin";
  Status st;
  std::unique_ptr<host::Device> dev = host::Device::connect(camera.uri(), co, &st);
  ASSERT_TRUE(dev) << st.to_string();
  protocol::SubscribeOptions so;
  so.stream = protocol::StreamKind::kEnhanced;
  so.codec = protocol::Codec::kRaw;
  std::unique_ptr<host::Subscription> sub = dev->subscribe(so, &st);
  ASSERT_TRUE(sub) << st.to_string();
  host::Frame frame;
  ASSERT_TRUE(sub->next(&frame, std::chrono::milliseconds(10000))) << "no frame through the SDK";
  EXPECT_EQ(160, frame.meta.width_px);

  // The C ABI in the same process, on the same library.
  EXPECT_STREQ(DEPTHCUE_VERSION_STRING, depthcue_version());
  depthcue_device* cdev = nullptr;
  ASSERT_EQ(DEPTHCUE_OK, depthcue_connect(camera.uri().c_str(), &cdev)) << depthcue_last_error();

  // Then GStreamer loads the plugin into this process (the registry is scanned
  // here, not in gst-plugin-scanner: that is where the second copy aborted).
  g_setenv("GST_REGISTRY", DEPTHCUE_GST_REGISTRY, TRUE);  // the gst tests' registry, built before them
  g_setenv("GST_PLUGIN_PATH", DEPTHCUE_GST_PLUGIN_DIR, TRUE);
  g_setenv("GST_REGISTRY_FORK", "no", TRUE);
  gst_init(nullptr, nullptr);
  GError* error = nullptr;
  GstPlugin* plugin = gst_plugin_load_file(DEPTHCUE_GST_PLUGIN_DIR "/libgstdepthcue.so", &error);
  ASSERT_NE(nullptr, plugin) << (error ? error->message : "no error");
  EXPECT_STREQ(DEPTHCUE_VERSION_STRING, gst_plugin_get_version(plugin));
  gst_object_unref(plugin);

  const std::string description =
      "depthcuesrc uri=" + camera.uri() + " stream=enhanced codec=jpeg num-buffers=3 ! appsink name=sink";
  GstElement* pipeline = gst_parse_launch(description.c_str(), &error);
  ASSERT_NE(nullptr, pipeline) << (error ? error->message : "no error");
  GstElement* sink = gst_bin_get_by_name(GST_BIN(pipeline), "sink");
  ASSERT_NE(GST_STATE_CHANGE_FAILURE, gst_element_set_state(pipeline, GST_STATE_PLAYING));
  int samples = 0;
  for (int i = 0; i < 3; ++i) {
    GstSample* s = gst_app_sink_try_pull_sample(GST_APP_SINK(sink), 10 * GST_SECOND);
    if (!s) break;
    ++samples;
    gst_sample_unref(s);
  }
  EXPECT_EQ(3, samples) << "frames through depthcuesrc";

  // While the plugin streams, the SDK's connection works on, and the device knows
  // every client's SDK version from its handshake: the same library's.
  protocol::Statistics stats;
  ASSERT_TRUE(dev->get_statistics(&stats).is_ok());
  const protocol::ConnectionStatistics* mine = connection_named(stats, "sdk-beside-plugin");
  const protocol::ConnectionStatistics* element = connection_named(stats, "depthcuesrc");
  ASSERT_NE(nullptr, mine);
  ASSERT_NE(nullptr, element);
  EXPECT_EQ(DEPTHCUE_VERSION_STRING, mine->sdk_version);
  EXPECT_EQ(DEPTHCUE_VERSION_STRING, element->sdk_version);
  EXPECT_TRUE(sub->next(&frame, std::chrono::milliseconds(10000))) << "the SDK's stream stopped";
  char info[8192];
  EXPECT_EQ(DEPTHCUE_OK, depthcue_get_info_json(cdev, info, sizeof info, nullptr)) << depthcue_last_error();
  EXPECT_NE(std::string::npos, std::string(info).find(DEPTHCUE_VERSION_STRING)) << info;

  gst_element_set_state(pipeline, GST_STATE_NULL);
  gst_object_unref(sink);
  gst_object_unref(pipeline);
  depthcue_disconnect(cdev);
  sub.reset();
  dev.reset();
  EXPECT_EQ(0, camera.stop());
}

}  // namespace
}  // namespace depthcue::testing
