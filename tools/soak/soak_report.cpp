#include "soak_report.h"

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "child_process.h"

namespace depthcue::soak {
namespace {

using nlohmann::json;

struct Check {
  std::string name;
  bool ok = false;
  std::string detail;
};

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

json to_json(const GrowthVerdict& v) {
  return {{"resource", to_string(v.resource)},
          {"first", v.first_value},
          {"peak", v.peak_value},
          {"reference_window_max", v.reference_max},
          {"final_window_max", v.final_max},
          {"tolerance", v.tolerance},
          {"reference_samples", v.reference_samples},
          {"final_samples", v.final_samples},
          {"slope_per_min_after_warmup", v.slope_per_min},
          {"grows", v.grows}};
}

}  // namespace

int write_report(const SoakResult& r) {
  const SoakOptions& o = r.options;
  std::vector<ResourceSample> samples;
  for (const auto& s : r.samples) samples.push_back(s.resources);
  const double duration = o.duration_s;
  const Windows w = windows_for(duration);
  std::vector<GrowthVerdict> verdicts;
  for (Resource res : {Resource::kRss, Resource::kFds, Resource::kThreads})
    verdicts.push_back(judge(samples, duration, res));

  std::vector<Check> checks;
  // 1. Nothing grows.
  for (const auto& v : verdicts) {
    checks.push_back({std::string("grows_not.") + to_string(v.resource), !v.grows,
                      v.decided ? "final window max " + fmt("%.0f", v.final_max) + " vs reference max " +
                                      fmt("%.0f", v.reference_max) + " + tolerance " + fmt("%.0f", v.tolerance)
                                : "a window had no sample"});
  }
  {
    const bool both = r.quiet.size() == 2 && r.quiet[0].reached && r.quiet[1].reached;
    std::string d = "quiet points not both reached";
    bool ok = false;
    if (both) {
      ok = r.quiet[1].fds <= r.quiet[0].fds && r.quiet[1].threads <= r.quiet[0].threads;
      d = "fds " + std::to_string(r.quiet[0].fds) + " -> " + std::to_string(r.quiet[1].fds) + ", threads " +
          std::to_string(r.quiet[0].threads) + " -> " + std::to_string(r.quiet[1].threads) + ", RSS " +
          std::to_string(r.quiet[0].rss_kib) + " -> " + std::to_string(r.quiet[1].rss_kib) + " KiB";
    }
    checks.push_back({"grows_not.quiet_points", ok, d});
  }
  // 2. No frame lost by a client that keeps up.
  for (const auto& k : r.keeping_up)
    checks.push_back({"kept_up." + k.name, k.kept_up(),
                      std::to_string(k.frames) + " frames, " + std::to_string(k.gaps) + " gaps (" +
                          std::to_string(k.lost) + " lost), " + std::to_string(k.out_of_order) + " out of order, " +
                          std::to_string(k.device_dropped) + " dropped on the device, " +
                          std::to_string(k.host_dropped) + " on the host" +
                          (k.first_gap.empty() ? "" : "; first gap: " + k.first_gap)});
  // 3. Saves interrupted by kill -9.
  auto save_kill_check = [&](const char* name, const SaveKillCounts& s, int required) {
    checks.push_back({name, s.passed(required),
                      std::to_string(s.loadable) + " of " + std::to_string(s.tries) + " kills left a loadable file (" +
                          std::to_string(required) + " required); " + std::to_string(s.restarts_saved) + " of " +
                          std::to_string(s.restarts_checked) + " restarts loaded it; " +
                          std::to_string(s.corrupt_recovered) + " of " + std::to_string(s.corrupt_written) +
                          " corrupt files recovered from" +
                          (s.failures.empty() ? "" : "; first failure: " + s.failures.front())});
  };
  if (o.save_kills > 0) save_kill_check("save_kill.store", r.save_kill.store, o.save_kills_required);
  if (o.daemon_kill_loops > 0) save_kill_check("save_kill.depthcued", r.save_kill.daemon, o.daemon_kills_required);
  // The run itself.
  checks.push_back({"daemon_alive", !r.daemon_died, r.daemon_died ? "depthcued died during the run" : ""});
  checks.push_back({"corrupt_config_at_start", r.startup_corrupt_said, r.startup_origin});
  checks.push_back({"first_frame", r.first_frame, ""});
  checks.push_back({"setup", r.setup_errors.empty(), r.setup_errors.empty() ? "" : r.setup_errors.front()});
  {
    int recovered = 0;
    std::string first_error;
    for (const auto& c : r.cameras) {
      recovered += c.recovered;
      if (!c.recovered && first_error.empty()) first_error = c.error;
    }
    checks.push_back({"camera_lost_and_back", !r.cameras.empty() && recovered == static_cast<int>(r.cameras.size()),
                      std::to_string(recovered) + " of " + std::to_string(r.cameras.size()) + " losses recovered" +
                          (first_error.empty() ? "" : "; " + first_error)});
  }
  checks.push_back({"config_changes", r.config.unexpected == 0 && r.config.sets > 0,
                    std::to_string(r.config.unexpected) + " unexpected answers" +
                        (r.config.errors.empty() ? "" : "; first: " + r.config.errors.front())});
  {
    const auto conn = r.churn_counts.find("connections");
    checks.push_back({"churn_ran", conn != r.churn_counts.end() && conn->second > 0 && !r.raw_counts.empty(), ""});
  }
  checks.push_back({"clean_stop", r.daemon_exit_status == 0 && r.ready_file_removed,
                    "exit status " + std::to_string(r.daemon_exit_status) +
                        (r.ready_file_removed ? "" : ", the ready file left behind")});
  checks.push_back({"final_config_loads", r.final_config_loads, r.final_config_error});
  bool passed = true;
  for (const auto& c : checks) passed = passed && c.ok;

  // --- JSON ---
  json j;
  j["passed"] = passed;
  j["started_utc"] = r.started_utc;
  j["finished_utc"] = r.finished_utc;
  j["machine"] = {{"host", r.host},
                  {"cores", r.cores},
                  {"load_1min_at_start", r.load_at_start},
                  {"load_1min_at_end", r.load_at_end},
                  {"load_15min_at_end", r.load_15min_at_end}};
  j["options"] = {{"duration_s", o.duration_s}, {"save_kills", o.save_kills},
                  {"save_kills_required", o.save_kills_required}, {"daemon_kill_loops", o.daemon_kill_loops},
                  {"daemon_kills_required", o.daemon_kills_required}, {"width", o.width},
                  {"height", o.height}, {"fps", o.fps}, {"seed", o.seed}, {"namespace", o.use_namespace}};
  j["daemon_command"] = r.daemon_command;
  j["daemon_preload"] = o.daemon_preload;
  j["elapsed_s"] = r.elapsed_s;
  j["windows"] = {{"warmup_s", w.warmup_s},
                  {"reference", {w.reference_begin_s, w.reference_end_s}},
                  {"final", {w.final_begin_s, w.final_end_s}}};
  j["growth"] = json::array();
  for (const auto& v : verdicts) j["growth"].push_back(to_json(v));
  j["quiet_points"] = json::array();
  for (const auto& q : r.quiet)
    j["quiet_points"].push_back({{"name", q.name}, {"reached", q.reached}, {"t_s", q.t_s}, {"rss_kib", q.rss_kib},
                                 {"fds", q.fds}, {"threads", q.threads}, {"connections", q.connections}});
  j["keeping_up"] = json::array();
  for (const auto& k : r.keeping_up)
    j["keeping_up"].push_back({{"name", k.name},
                               {"stream", k.stream},
                               {"codec", k.codec},
                               {"frames", k.frames},
                               {"stale", k.stale},
                               {"plain", k.plain},
                               {"gaps", k.gaps},
                               {"lost", k.lost},
                               {"out_of_order", k.out_of_order},
                               {"stale_out_of_place", k.stale_out_of_place},
                               {"first_sequence", k.first_sequence},
                               {"last_sequence", k.last_sequence},
                               {"device_dropped", k.device_dropped},
                               {"host_dropped", k.host_dropped},
                               {"longest_wait_s", k.longest_wait_s},
                               {"first_gap", k.first_gap},
                               {"kept_up", k.kept_up()}});
  j["config_changes"] = {{"sets", r.config.sets},
                         {"reconfigurations", r.config.reconfigurations},
                         {"saves", r.config.saves},
                         {"resets", r.config.resets},
                         {"statistics_reads", r.config.reads},
                         {"refused_as_expected", r.config.refused_as_expected},
                         {"aborted_as_expected", r.config.aborted_as_expected},
                         {"unexpected", r.config.unexpected},
                         {"errors", r.config.errors}};
  j["churn"] = {{"counts", r.churn_counts}, {"error_count", r.churn_error_count}, {"errors", r.churn_errors}};
  j["raw_clients"] = {{"counts", r.raw_counts}, {"error_count", r.raw_error_count}, {"errors", r.raw_errors}};
  j["camera_losses"] = json::array();
  for (const auto& c : r.cameras)
    j["camera_losses"].push_back({{"killed_at_s", c.killed_at_s},
                                  {"lost_after_ms", c.lost_after_ms},
                                  {"back_after_ms", c.back_after_ms},
                                  {"recovered", c.recovered},
                                  {"error", c.error}});
  auto save_kill_json = [](const SaveKillCounts& s) {
    return json{{"loops", s.loops},
                {"tries", s.tries},
                {"loadable", s.loadable},
                {"restarts_checked", s.restarts_checked},
                {"restarts_saved", s.restarts_saved},
                {"kills_inside_write", s.kills_inside_write},
                {"temporaries_left_at_start", s.temporaries_left_at_start},
                {"saves_completed", s.saves_completed},
                {"sets_completed", s.sets_completed},
                {"corrupt_written", s.corrupt_written},
                {"corrupt_recovered", s.corrupt_recovered},
                {"corrupt_kinds", s.corrupt_kinds},
                {"try_ms_p50", s.try_ms_p50},
                {"try_ms_p95", s.try_ms_p95},
                {"try_ms_max", s.try_ms_max},
                {"start_ms_p50", s.start_ms_p50},
                {"elapsed_s", s.elapsed_s},
                {"failure_count", s.failure_count},
                {"failures", s.failures}};
  };
  j["save_kill"] = {{"store", save_kill_json(r.save_kill.store)}, {"depthcued", save_kill_json(r.save_kill.daemon)}};
  j["startup_origin"] = r.startup_origin;
  if (r.final_statistics_read) {
    const auto& f = r.final_statistics;
    j["device_statistics_at_end"] = {{"uptime_s", f.uptime_s},
                                     {"frames_captured", f.frames_captured},
                                     {"frames_processed", f.frames_processed},
                                     {"frames_dropped_before_processing", f.frames_dropped_before_processing},
                                     {"frames_failed", f.frames_failed},
                                     {"frames_plain", f.frames_plain},
                                     {"frames_deadline_missed", f.frames_deadline_missed},
                                     {"frames_dropped_subscribers", f.frames_dropped_subscribers},
                                     {"frame_queue_bytes_max", f.frame_queue_bytes_max},
                                     {"camera_lost", f.capture.camera_lost},
                                     {"camera_returned", f.capture.camera_returned},
                                     {"matcher", f.matcher}};
  }
  j["daemon_exit_status"] = r.daemon_exit_status;
  j["ready_file_removed"] = r.ready_file_removed;
  j["checks"] = json::array();
  for (const auto& c : checks) j["checks"].push_back({{"name", c.name}, {"ok", c.ok}, {"detail", c.detail}});
  bool written = write_file(o.out_dir + "/summary.json", j.dump(2) + "\n").is_ok();

  // --- samples ---
  {
    std::ostringstream csv;
    csv << "t_s,rss_kib,fds,threads,connections,frames_processed,processed_fps,camera_connected,frame_queue_bytes,"
           "quiet\n";
    for (const auto& s : r.samples) {
      csv << fmt("%.1f", s.resources.t_s) << ',' << s.resources.rss_kib << ',' << s.resources.fds << ','
          << s.resources.threads << ',';
      if (s.statistics)
        csv << s.connections << ',' << s.frames_processed << ',' << fmt("%.2f", s.processed_fps) << ','
            << (s.camera_connected ? 1 : 0) << ',' << s.frame_queue_bytes;
      else
        csv << ",,,,";
      csv << ',' << (s.quiet ? 1 : 0) << '\n';
    }
    written = write_file(o.out_dir + "/samples.csv", csv.str()).is_ok() && written;
  }

  // --- text ---
  std::ostringstream t;
  t << "depthcue-soak: " << (passed ? "PASSED" : "FAILED") << " -- " << fmt("%.0f", r.elapsed_s) << " s against "
    << o.depthcued << " (" << r.started_utc << " .. " << r.finished_utc << ", " << r.host << ", " << r.cores
    << " cores, load " << fmt("%.2f", r.load_at_start) << " at start, " << fmt("%.2f", r.load_at_end)
    << " at end)\n";
  if (!o.daemon_preload.empty()) t << "the device under test ran with LD_PRELOAD=" << o.daemon_preload << "\n";
  t << "resources of depthcued, sampled every second (" << r.samples.size() << " samples; warm-up "
    << fmt("%.0f", w.warmup_s) << " s, reference window [" << fmt("%.0f", w.reference_begin_s) << ", "
    << fmt("%.0f", w.reference_end_s) << ") s, final window [" << fmt("%.0f", w.final_begin_s) << ", "
    << fmt("%.0f", w.final_end_s) << "] s):\n";
  for (const auto& v : verdicts)
    t << "  " << to_string(v.resource) << ": first " << fmt("%.0f", v.first_value) << ", reference max "
      << fmt("%.0f", v.reference_max) << ", final max " << fmt("%.0f", v.final_max) << " (tolerance "
      << fmt("%.0f", v.tolerance) << "), peak " << fmt("%.0f", v.peak_value) << ", slope after the warm-up "
      << fmt("%+.2f", v.slope_per_min) << "/min: " << (v.grows ? "GROWS" : "does not grow") << "\n";
  for (const auto& q : r.quiet)
    t << "  quiet point " << q.name << " (" << fmt("%.0f", q.t_s) << " s): "
      << (q.reached ? std::to_string(q.fds) + " fds, " + std::to_string(q.threads) + " threads, " +
                          std::to_string(q.rss_kib) + " KiB RSS, " + std::to_string(q.connections) + " connections"
                    : std::string("not reached"))
      << "\n";
  t << "clients that keep up:\n";
  for (const auto& k : r.keeping_up)
    t << "  " << k.name << ": " << k.frames << " frames (sequence " << k.first_sequence << ".." << k.last_sequence
      << "), " << k.stale << " stale, " << k.plain << " plain, " << k.gaps << " gaps / " << k.lost << " lost, "
      << k.out_of_order << " out of order, dropped " << k.device_dropped << " on the device / " << k.host_dropped
      << " on the host, longest wait " << fmt("%.2f", k.longest_wait_s) << " s\n";
  t << "configuration changes: " << r.config.sets << " sets, " << r.config.reconfigurations << " reconfigurations, "
    << r.config.saves << " saves, " << r.config.resets << " resets, " << r.config.refused_as_expected
    << " refused as they should be, " << r.config.aborted_as_expected << " stale conditional sets aborted, "
    << r.config.unexpected << " unexpected\n";
  t << "churning clients:";
  for (const auto& [k, v] : r.churn_counts) t << " " << k << "=" << v;
  t << " (" << r.churn_error_count << " failed";
  if (!r.churn_errors.empty()) t << "; first: " << r.churn_errors.front();
  t << ")\nraw clients:";
  for (const auto& [k, v] : r.raw_counts) t << " " << k << "=" << v;
  t << " (" << r.raw_error_count << " failed";
  if (!r.raw_errors.empty()) t << "; first: " << r.raw_errors.front();
  t << ")\ncamera losses:";
  for (const auto& c : r.cameras)
    t << " [at " << fmt("%.0f", c.killed_at_s) << " s: lost after " << fmt("%.0f", c.lost_after_ms)
      << " ms, back " << fmt("%.0f", c.back_after_ms) << " ms after the restart"
      << (c.recovered ? "" : ", NOT RECOVERED: " + c.error) << "]";
  t << "\n";
  auto save_kill_text = [&](const char* who, const SaveKillCounts& s) {
    t << "kill -9 during saves, " << who << " (" << s.loops << (s.loops == 1 ? " loop" : " loops") << "): "
      << s.loadable << " of " << s.tries << " left a loadable config.json; " << s.restarts_saved << " of "
      << s.restarts_checked << " restarts loaded it; " << s.kills_inside_write
      << " kills landed inside a save's write (a temporary left behind; " << s.temporaries_left_at_start
      << " not removed by the next start); " << s.corrupt_recovered << " of " << s.corrupt_written
      << " corrupt files written while stopped were recovered from; a try took " << fmt("%.1f", s.try_ms_p50)
      << " ms (p50), " << fmt("%.1f", s.try_ms_p95) << " ms (p95), start to saving " << fmt("%.1f", s.start_ms_p50)
      << " ms (p50); " << fmt("%.0f", s.elapsed_s) << " s in all";
    if (s.saves_completed > 0) t << "; " << s.saves_completed << " saves and " << s.sets_completed << " sets completed";
    t << "\n";
    for (const auto& f : s.failures) t << "  failure: " << f << "\n";
  };
  if (o.save_kills > 0) save_kill_text("the configuration store", r.save_kill.store);
  if (o.daemon_kill_loops > 0) save_kill_text("depthcued", r.save_kill.daemon);
  if (r.final_statistics_read) {
    const auto& f = r.final_statistics;
    t << "device at the end: " << f.frames_processed << " frames processed (" << f.frames_plain << " plain, "
      << f.frames_deadline_missed << " past the deadline), " << f.frames_dropped_subscribers
      << " dropped for slow subscribers, camera lost " << f.capture.camera_lost << " / returned "
      << f.capture.camera_returned << ", matcher " << f.matcher << "\n";
  }
  t << "checks:\n";
  for (const auto& c : checks)
    t << "  " << (c.ok ? "ok    " : "FAILED") << " " << c.name << (c.detail.empty() ? "" : ": " + c.detail) << "\n";
  written = write_file(o.out_dir + "/summary.txt", t.str()).is_ok() && written;
  std::fputs(t.str().c_str(), stdout);
  if (!written) std::fprintf(stderr, "depthcue-soak: cannot write the summary into %s\n", o.out_dir.c_str());
  std::fflush(stdout);
  return passed ? 0 : 1;
}

}  // namespace depthcue::soak
