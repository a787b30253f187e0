// depthcue-soak: a bounded soak of depthcued on loopback, with faults (soak.h;
// docs/BENCHMARKS.md, "Soak").
//
//   depthcue-soak --depthcued PATH [--duration-s 600] [--save-kills 1000]
//                 [--save-kills-required N] [--daemon-kill-loops 2] [--daemon-kills-required 50]
//                 [--out DIR] [--fake-camera PATH] [--store-saver PATH] [--seed N]
//
// Exit status: 0 every target met, 1 one missed (summary.txt says which), 2 a bad
// command line, 77 it cannot run here (no network namespace, no fake camera).
#include <CLI/CLI.hpp>
#include <cstdio>

#include "soak.h"

int main(int argc, char** argv) {
  depthcue::soak::SoakOptions o;
  o.fake_camera = "/usr/bin/arv-fake-gv-camera-0.8";
  o.out_dir = "soak-out";
  int required = -1;
  bool host_loopback = false;
  CLI::App app{"depthcue-soak: depthcued on loopback for a bounded time, with clients that keep up, churn, stall "
               "and drop, configuration changes, the camera lost and back, corrupt config files and saves cut "
               "short by kill -9; samples its RSS, fds and threads every second and judges them"};
  app.add_option("--depthcued", o.depthcued, "the depthcued executable under test")->required();
  app.add_option("--fake-camera", o.fake_camera, "Aravis's fake GigE Vision camera (aravis-tools)")
      ->capture_default_str();
  app.add_option("--duration-s", o.duration_s, "length of the run, [30, 86400] s")
      ->check(CLI::Range(30.0, 86400.0))
      ->capture_default_str();
  o.store_saver = DEPTHCUE_SOAK_STORE_SAVER;
  app.add_option("--store-saver", o.store_saver, "depthcue-soak-store-saver (the configuration store alone)")
      ->capture_default_str();
  app.add_option("--save-kills", o.save_kills,
                 "kill -9 tries during the configuration store's saves, [0, 1000000] (0: none)")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  app.add_option("--save-kills-required", required,
                 "how many of them must have run for the target to be met [default: --save-kills]");
  app.add_option("--daemon-kill-loops", o.daemon_kill_loops,
                 "loops of kill -9 tries during depthcued's saves, side by side, for the whole run, [0, 8]")
      ->check(CLI::Range(0, 8))
      ->capture_default_str();
  app.add_option("--daemon-kills-required", o.daemon_kills_required,
                 "how many depthcued tries must have run for the target to be met")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  app.add_option("--out", o.out_dir, "folder for the logs, samples.csv, summary.json and summary.txt")
      ->capture_default_str();
  app.add_option("--size", o.width, "width of each camera view (the height is 3/4 of it), [64, 1024]")
      ->check(CLI::Range(64, 1024))
      ->capture_default_str();
  app.add_option("--fps", o.fps, "camera frame rate, [1, 60]")->check(CLI::Range(1, 60))->capture_default_str();
  app.add_option("--seed", o.seed, "seed of every random choice")->capture_default_str();
  app.add_option("--daemon-preload", o.daemon_preload,
                 "a library LD_PRELOADed into the device under test (depthcue_soak_leak_shim: a planted leak, to "
                 "see the rule catch it)");
  app.add_flag("--host-loopback", host_loopback,
               "run on the host's own loopback instead of a network namespace of its own (UDP port 3956 and "
               "127.0.0.2-3 must be free)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  o.height = o.width * 3 / 4;
  o.save_kills_required = required < 0 ? o.save_kills : required;
  if (o.save_kills_required > o.save_kills) {
    std::fprintf(stderr, "depthcue-soak: --save-kills-required is above --save-kills\n");
    return 2;
  }
  o.use_namespace = !host_loopback;
  return depthcue::soak::run_soak(o);
}
