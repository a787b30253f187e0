// depthcue-soak: a bounded run against a real depthcued on loopback, with faults
// (docs/BENCHMARKS.md, "Soak").
//
// In a network namespace of its own, the soak starts Aravis's fake GigE Vision
// camera (arv-fake-gv-camera-0.8, a separate process) and depthcued streaming from
// it (a corrupt config.json written before the start: the device must come up on
// its defaults and say so), then, for `duration_s`:
//   - two clients that keep up (host SDK, one enhanced raw, one raw-left JPEG)
//     count every frame's output_sequence: no gap may appear, and the device and
//     the host must drop nothing for them;
//   - churning SDK clients connect, subscribe (every stream and codec, rate
//     limits, callbacks, several subscriptions), stall (read nothing for seconds),
//     take snapshots and drop; raw clients stop reading with full socket buffers,
//     stop inside a record header, send garbage, reset mid-frame, or leave before
//     their HELLO;
//   - a client changes the configuration without pause (per-frame controls,
//     refused values, stale conditional sets, the reconfigurations
//     decomposition.levels and stereo.max_disparity_px, resets, saves);
//   - the camera is lost (its process SIGKILLed) and comes back, several times;
//   - saves interrupted by kill -9 (save_kill.h): 1000 tries of the device's
//     configuration store in a small program of its own and, beside them for the
//     whole run, depthcued processes, with corrupt config files written while
//     nothing runs;
//   - every second, depthcued's RSS, open fds and threads from /proc (growth.h:
//     the rule), and twice a quiet point (no churning client: the same fixed
//     connections) compared exactly.
// The summary is summary.json and summary.txt in the output folder, with every
// sample in samples.csv.
#pragma once

#include <string>

namespace depthcue::soak {

struct SoakOptions {
  std::string depthcued;      ///< the executable under test
  std::string fake_camera;    ///< arv-fake-gv-camera-0.8
  std::string store_saver;    ///< depthcue-soak-store-saver (save_kill.h)
  std::string out_dir;        ///< created; logs, samples and the summary go here
  double duration_s = 600;
  int save_kills = 1000;          ///< kill -9 tries of the store saver (the loop stops at the end of the run too)
  int save_kills_required = 1000; ///< how many of them must have run for the target to be met
  int daemon_kill_loops = 2;      ///< kill -9 tries of depthcued until the end, in this many loops
  int daemon_kills_required = 50; ///< how many of those must have run
  int width = 160, height = 120, fps = 10;  ///< of each camera view (side by side)
  unsigned seed = 1;
  bool use_namespace = true;  ///< false: the host's own loopback (the fake camera's UDP 3956 must be free)
  /// LD_PRELOADed into the device under test (the leak shim, to show the rule
  /// sees a leak); empty: none.
  std::string daemon_preload;
};

/// Runs the soak; the exit status: 0 every target met, 1 one missed, 77 it could
/// not run here (no namespace, no fake camera), with the reason on stderr.
int run_soak(const SoakOptions& options);

}  // namespace depthcue::soak
