// libgstdepthcue.so: the GStreamer plugin of depthcue (one element, depthcuesrc).
#include <gst/gst.h>

#include "depthcue/version.h"
#include "depthcue_src.h"

#define PACKAGE "depthcue"

static gboolean plugin_init(GstPlugin* plugin) { return GST_ELEMENT_REGISTER(depthcuesrc, plugin); }

GST_PLUGIN_DEFINE(GST_VERSION_MAJOR, GST_VERSION_MINOR, depthcue,
                  "depthcue stereo camera: the depth-cue enhanced, raw and disparity streams", plugin_init,
                  DEPTHCUE_VERSION_STRING, "Proprietary", "depthcue", "Unknown package origin")
