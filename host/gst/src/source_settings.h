// depthcuesrc: the element's settings as the host SDK takes them, and its latency.
//
// Thread-safety: pure functions; LatencyTracker is thread-bound (the element's
// streaming thread; the element copies its values out under its lock).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "depthcue/protocol/types.h"
#include "depthcue/status.h"

namespace depthcue::gst {

/// The `effects` property as one configuration update: a comma- or
/// space-separated list of the effects to switch on ("dof,contrast"), every
/// other effect off; "none" switches all off. The assignments Device::set takes
/// ("dof.enabled=on", "contrast.enabled=on", "usm.enabled=off", ...). An empty
/// text leaves the device's effects (no assignments). kInvalidArgument naming
/// the property and the bad name ("effects: 'sparkle' is not an effect (dof,
/// contrast, usm, desat, or none)").
Status effects_assignments(const std::string& text, std::vector<std::string>* out);

/// The latency the element reports (GST_QUERY_LATENCY, always live).
///
/// A buffer's PTS is its exposure time, and it leaves the element when the
/// frame has come through the device (processing, encoding, sending), the link
/// and the SDK's queue: its age. A sink that synchronises shows it at PTS + the
/// pipeline's latency, so the minimum latency must cover the ages. Before any
/// frame it is what the device reports for its pipeline (exposure -> last byte
/// sent, p99 over its statistics window), or, from a device that has sent no
/// frame yet, its capture -> processed mean, or else one frame period. Once
/// frames flow, the element measures each frame's age when it pushes it; an age
/// above the minimum raises the minimum to 1.25 times that age (rounded up to
/// the millisecond: the headroom keeps a jittery stream from raising it at
/// every frame), and the element posts a LATENCY message so that the pipeline
/// re-reads it. It never lowers it while running: a latency that shrinks would
/// make a sink drop the frames in between. The maximum is the minimum plus the
/// frames the device and the SDK may queue for it, one frame period each.
/// An age above kMaxAgeNs is not taken for a latency (a broken or hostile
/// device's timestamp would hold every frame of the pipeline back by it): the
/// frame still goes out, stamped with it, and a syncing sink drops it as late.
class LatencyTracker {
 public:
  static constexpr std::int64_t kMaxAgeNs = 1'000'000'000;
  /// Starts from what the device reports (see above); `fps` <= 0: unknown.
  void reset(const protocol::Statistics& device, double fps, int queued_frames);
  /// One frame's age at push, ns. True: the minimum rose (post a LATENCY message).
  bool observe(std::int64_t age_ns);
  std::uint64_t min_ns() const { return min_ns_; }
  std::uint64_t max_ns() const { return max_ns_; }

 private:
  std::uint64_t min_ns_ = 0, max_ns_ = 0, period_ns_ = 0;
  int queued_frames_ = 0;
};

}  // namespace depthcue::gst
