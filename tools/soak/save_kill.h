// depthcue-soak: saves cut short by kill -9, and corrupt configuration files
// written while the device is stopped.
//
// One try: start a saver on a config folder of its own; it loads the folder
// (saying what it loaded), then one thread changes the configuration without
// pause while another saves it without pause; once a save has completed, wait a
// random time in [0, max_kill_delay] and kill -9. Then the file must load:
// config.json is read and parsed by the device's own loader
// (persisted_config_from_json, which also validates it), its focus distance
// must be one the setter set, and the next start must report it as what it
// loaded ("saved (...)"), not the last-good copy or the defaults. A temporary
// left behind shows that the kill landed inside a save's write (the next start
// must remove it).
//
// Two savers:
//   - depthcued itself (a tiny test-pattern source), changed and saved by two
//     host-SDK clients on connections of their own (the device serves them on
//     threads of their own, so a save runs while a change is being made). A try
//     costs a process start: depthcued loads about 200 shared libraries (OpenCV's
//     image codecs pull in GDAL and more), some 0.2 s of CPU, seconds of waiting
//     on a loaded 2-core machine; several loops run side by side.
//   - depthcue-soak-store-saver: the device's configuration store
//     (device/service/src/config_store.cpp, compiled into a small program with
//     nothing else), its update() and save() on two threads, reporting its
//     load() origin; a few milliseconds a try, so that the 1000 tries fit.
//
// Every few tries of a loop (store_corrupt_every, daemon_corrupt_every) a corrupt config.json is written after
// the kill, while nothing runs (cut short, random bytes, bytes that are not
// UTF-8, an empty file, a value out of range, a FIFO, a symbolic link): the next
// start must come up on the last-good copy, say that config.json is unusable, and
// keep it as config.json.corrupt. Those starts are counted apart.
//
// Thread-safety: thread-bound.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace depthcue::soak {

struct SaveKillOptions {
  std::string depthcued;            ///< the device executable
  std::string store_saver;          ///< depthcue-soak-store-saver
  std::string dir;                  ///< a folder of its own (a folder per loop in it)
  int store_tries = 1000;           ///< kills of the store saver (or fewer, at the time limit),
  int store_loops = 4;              ///< in this many loops side by side (a try is mostly waiting);
  int daemon_loops = 2;             ///< beside them, depthcued in this many loops,
  double time_limit_s = 600;        ///< until this much time has passed since the start
  /// A corrupt file after every this many tries of a loop (0: never): the store's,
  /// depthcued's (whose tries are fewer: so that its own start is tried on each kind).
  int store_corrupt_every = 50, daemon_corrupt_every = 5;
  int max_kill_delay_us = 20000;
  unsigned seed = 1;
};

/// The tries of one kind of saver.
struct SaveKillCounts {
  int loops = 0;
  int tries = 0;                    ///< kills made
  int loadable = 0;                 ///< tries after which config.json loaded and held a value set
  /// Starts that read a kill's config.json (every try's but those whose file was
  /// then replaced by a corrupt one), and of them those that loaded it ("saved (...)").
  int restarts_checked = 0;
  int restarts_saved = 0;
  int kills_inside_write = 0;       ///< tries that left a temporary file behind
  int temporaries_left_at_start = 0;  ///< temporaries still there once a saver had loaded (must be 0)
  std::uint64_t saves_completed = 0, sets_completed = 0;  ///< depthcued's (the SDK counts them)
  int corrupt_written = 0, corrupt_recovered = 0;
  std::vector<std::string> corrupt_kinds;  ///< the kinds written, in order
  double try_ms_p50 = 0, try_ms_p95 = 0, try_ms_max = 0;
  double start_ms_p50 = 0;          ///< process start to loaded (and, depthcued, ready)
  double elapsed_s = 0;
  std::vector<std::string> failures;  ///< the first few, each one line
  int failure_count = 0;
  /// Every try's file loaded, and at least `min_tries` were made.
  bool passed(int min_tries) const {
    return failure_count == 0 && tries >= min_tries && loadable == tries && restarts_saved == restarts_checked &&
           restarts_checked == tries - corrupt_written && temporaries_left_at_start == 0 &&
           corrupt_recovered == corrupt_written;
  }
};

struct SaveKillResult {
  SaveKillCounts store, daemon;
};

/// Runs the tries (see above) until done, opts.time_limit_s, or `stop`.
SaveKillResult run_save_kill(const SaveKillOptions& opts, const std::atomic<bool>& stop);

}  // namespace depthcue::soak
