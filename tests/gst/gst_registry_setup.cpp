// The GStreamer registry of the gst tests, built once before them (the CTest
// fixture gst_registry): GStreamer scans every installed plugin and the one of
// this build tree into DEPTHCUE_GST_REGISTRY, in this process (a plugin built
// under sanitizers loads only into a program built with them, not into
// gst-plugin-scanner). The test programs then find every plugin in the cache
// and scan none. Exits non-zero, saying why, if depthcuesrc is not in it.
// Under ASan it runs without LeakSanitizer (tests/gst/CMakeLists.txt): GLib
// drops its quark table's old array on purpose each time the table grows, and
// only a scan of every plugin grows it.
#include <gst/gst.h>

#include <cstdio>

int main() {
  g_setenv("GST_REGISTRY", DEPTHCUE_GST_REGISTRY, TRUE);
  g_setenv("GST_PLUGIN_PATH", DEPTHCUE_GST_PLUGIN_DIR, TRUE);
  g_setenv("GST_REGISTRY_FORK", "no", TRUE);
  gst_init(nullptr, nullptr);
  GstPluginFeature* feature =
      gst_registry_find_feature(gst_registry_get(), "depthcuesrc", GST_TYPE_ELEMENT_FACTORY);
  if (!feature) {
    std::fprintf(stderr, "depthcuesrc is not in the registry %s after scanning %s (is libgstdepthcue.so there?)\n",
                 DEPTHCUE_GST_REGISTRY, DEPTHCUE_GST_PLUGIN_DIR);
    return 1;
  }
  gst_object_unref(feature);
  GList* plugins = gst_registry_get_plugin_list(gst_registry_get());
  std::printf("registry %s: %u plugins, depthcuesrc among them\n", DEPTHCUE_GST_REGISTRY, g_list_length(plugins));
  gst_plugin_list_free(plugins);
  return 0;
}
