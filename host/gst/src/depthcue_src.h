// depthcuesrc: a live GStreamer source of a depthcue camera's stream, on the
// host SDK (docs/SDK.md, "GStreamer").
//
//   gst-launch-1.0 depthcuesrc uri=tcp://192.168.1.20:7530 ! jpegdec ! videoconvert ! autovideosink
//
// A GstPushSrc, live, in TIME format. start() (READY -> PAUSED) connects with
// host::Device::connect, applies `focus-m` and `effects` and subscribes; stop()
// unsubscribes and disconnects. Buffers carry the exposure time as their PTS
// (exposure_clock.h), the caps of frame_caps.h and the latency of
// source_settings.h (LatencyTracker). A lost connection is the SDK's to
// reconnect: the element posts a WARNING message (details "depthcue-event" =
// "reconnecting") and keeps its stream, then an INFO ("reconnected"); only a
// connection the SDK gives up (refused credentials, another protocol major) is
// an ERROR.
//
// Thread-safety: a GstElement; properties may be set from any thread (focus-m
// and effects apply to the device at once while it is connected), the rest runs
// on GstBaseSrc's threads.
#pragma once

#include <gst/base/gstpushsrc.h>

G_BEGIN_DECLS

#define GST_TYPE_DEPTHCUE_SRC (gst_depthcue_src_get_type())
G_DECLARE_FINAL_TYPE(GstDepthcueSrc, gst_depthcue_src, GST, DEPTHCUE_SRC, GstPushSrc)

GST_ELEMENT_REGISTER_DECLARE(depthcuesrc);

G_END_DECLS
