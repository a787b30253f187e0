// depthcue-soak: what a run found, the targets it is judged by, and the summary
// it writes (summary.json, summary.txt, samples.csv).
//
// The targets (each must hold for exit status 0):
//   1. nothing grows: RSS, fds and threads by the windows rule (growth.h), and
//      fds and threads at the quiet point at the end not above those after the
//      warm-up;
//   2. no frame is lost by a client that keeps up: each of them received frames,
//      with no gap, repeat or misplaced stale frame in output_sequence, and the
//      device and the host dropped none of its frames;
//   3. every kill -9 during a save left a loadable config.json (save_kill.h), and
//      at least SoakOptions::save_kills_required tries were made;
// and the run itself must hold together: depthcued never died, came up on its
// defaults saying that the corrupt config.json was unusable, reported every loss
// of the camera and streamed again after each return, refused what it should
// (no unexpected answer to the configuration changer), stopped with exit status 0
// on SIGTERM, removed its ready file, and left a config.json that loads.
// The churning clients' and raw clients' failures are reported, not judged (a
// slow machine refuses or times out some).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "depthcue/protocol/types.h"
#include "growth.h"
#include "save_kill.h"
#include "soak.h"

namespace depthcue::soak {

struct SampleRow {
  ResourceSample resources;
  bool statistics = false;  ///< the device's statistics were read with it
  int connections = 0;
  std::uint64_t frames_processed = 0;
  bool camera_connected = false;
  std::uint64_t frame_queue_bytes = 0;
  double processed_fps = 0;
  bool quiet = false;
};

struct KeepingUpResult {
  std::string name, stream, codec;
  std::uint64_t frames = 0, stale = 0, gaps = 0, lost = 0, out_of_order = 0, stale_out_of_place = 0;
  std::uint64_t first_sequence = 0, last_sequence = 0;
  std::uint64_t device_dropped = 0;  ///< the last frame's subscription_dropped_frames
  std::uint64_t host_dropped = 0;    ///< Subscription::dropped_on_host()
  std::uint64_t plain = 0;           ///< frames that came as the plain picture
  double longest_wait_s = 0;         ///< the longest time between two live frames
  std::string first_gap;
  bool ended_early = false, connection_lost = false;
  bool kept_up() const {
    return frames > 0 && gaps == 0 && out_of_order == 0 && stale_out_of_place == 0 && device_dropped == 0 &&
           host_dropped == 0 && !ended_early && !connection_lost;
  }
};

struct ConfigCounts {
  long sets = 0, reconfigurations = 0, saves = 0, resets = 0, reads = 0;
  long refused_as_expected = 0, aborted_as_expected = 0;
  int unexpected = 0;
  std::vector<std::string> errors;
};

struct CameraCycle {
  double killed_at_s = 0;
  double lost_after_ms = 0;  ///< SIGKILL -> the device's statistics say not connected
  double back_after_ms = 0;  ///< the camera's new process -> connected again
  bool lost_reported = false, frames_after = false, recovered = false;
  std::string error;
};

struct QuietPoint {
  std::string name;
  bool reached = false;
  double t_s = 0;
  std::uint64_t rss_kib = 0;
  int fds = 0, threads = 0, connections = 0;
};

struct SoakResult {
  SoakOptions options;
  std::string started_utc, finished_utc, host;
  int cores = 0;
  double load_at_start = 0, load_at_end = 0, load_15min_at_end = 0;
  std::vector<std::string> daemon_command;
  std::string startup_origin;
  bool startup_corrupt_said = false;
  bool first_frame = false;
  double elapsed_s = 0;
  std::vector<SampleRow> samples;
  std::vector<QuietPoint> quiet;
  std::vector<KeepingUpResult> keeping_up;
  ConfigCounts config;
  std::map<std::string, long> churn_counts, raw_counts;
  std::vector<std::string> churn_errors, raw_errors, setup_errors;
  int churn_error_count = 0, raw_error_count = 0;
  std::vector<CameraCycle> cameras;
  SaveKillResult save_kill;
  bool daemon_died = false;
  bool final_statistics_read = false;
  protocol::Statistics final_statistics;
  int daemon_exit_status = -1;
  bool ready_file_removed = false;
  bool final_config_loads = false;
  std::string final_config_error;
};

/// Judges the run by the targets above, writes summary.json, summary.txt and
/// samples.csv into options.out_dir, prints the text, and returns the exit status
/// (0 every target met, 1 not).
int write_report(const SoakResult& r);

}  // namespace depthcue::soak
