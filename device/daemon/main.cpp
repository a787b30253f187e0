// depthcued: the depthcue device service (docs/DEVICE.md).
//
//   depthcued [--source synthetic|replay:DIR|test-pattern] [--listen tcp://HOST:PORT|usb|usb:FFS_DIR ...]
//             [--config-dir DIR] [--backend cpu|cuda|auto] [--size WxH] [--fps N] ...
//
// --listen may be given more than once (TCP and USB at the same time).
//
// Access (docs/SECURITY.md): a listener on a loopback address is open (every
// connection may change the configuration); every other one (0.0.0.0, a network
// address, USB) gives a connection a role only by its credentials (viewer or
// installer, from --credentials-file), unless --allow-unauthenticated opens them
// all (logged as a warning); --require-credentials closes loopback too.
//
// Under a service manager (NOTIFY_SOCKET set: the Type=notify unit of
// device/systemd) it says READY=1 once it listens and the first frame is out (or
// the camera is found missing), keeps a STATUS line, pings the watchdog only while
// the frame loop turns (systemd_notifier.h), and says STOPPING=1 when it stops.
//
// Runs until SIGTERM or SIGINT, then stops cleanly (every client gets a GOODBYE).
// Exit status: 0 after a clean stop, 2 for a bad command line, 1 when the service
// cannot start (the reason is logged in one line).
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "depthcue/device/config_store.h"
#include "depthcue/capture/frame_source.h"
#include "depthcue/device/peer_log.h"
#include "depthcue/device/service.h"
#include "depthcue/device/systemd_notifier.h"
#include "depthcue/protocol/tcp.h"
#include "depthcue/protocol/version.h"
#include "depthcue/version.h"
#ifdef DEPTHCUE_WITH_WEB
#include "depthcue/web/web_server.h"
#endif

namespace {

using namespace depthcue;

// SIGTERM and SIGINT are blocked before any library's initialiser runs (the
// executable's preinit functions run first), not only once main() starts: a stop
// asked for in the first milliseconds waits for sigwait() below instead of
// killing the process.
void block_stop_signals(int, char**, char**) {
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
}
__attribute__((section(".preinit_array"), used)) void (*const preinit_block_stop_signals)(int, char**,
                                                                                         char**) = block_stop_signals;

// mkdir -p
bool make_dirs(const std::string& path, std::string* why) {
  std::string cur;
  for (std::size_t i = 0; i <= path.size(); ++i) {
    if (i == path.size() || path[i] == '/') {
      if (!cur.empty() && ::mkdir(cur.c_str(), 0755) != 0 && errno != EEXIST) {
        *why = cur + ": " + std::strerror(errno);
        return false;
      }
    }
    if (i < path.size()) cur += path[i];
  }
  return true;
}

std::string default_config_dir() {
  if (const char* x = std::getenv("XDG_STATE_HOME"); x && *x) return std::string(x) + "/depthcue";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.local/state/depthcue";
  return "/var/lib/depthcue";
}

int fail(const std::string& what) {
  spdlog::error("{}", what);
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  // Signals are taken by sigwait() in main; every thread started below inherits the mask.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  signal(SIGPIPE, SIG_IGN);

  device::ServiceOptions o;
  std::string size = "1280x720";
  std::string backend = "auto";
  std::string discovery = "7531";
  std::string ready_file;
  std::string log_level = "info";
  std::vector<std::string> listen;
  int heartbeat_ms = 1000, idle_ms = 10000;
  int deadline_ms = static_cast<int>(device::kDefaultFrameDeadline.count());
  o.config_dir = default_config_dir();
  bool no_config = false;
  std::string credentials_file;
  bool allow_unauthenticated = false, require_credentials = false;
  std::string web;

  CLI::App app{"depthcued " + std::string(protocol::kSoftwareVersion) +
               ": the depthcue device service (capture, stereo, depth cues, streaming, control)"};
  app.set_version_flag("--version", std::string("depthcued ") + DEPTHCUE_VERSION_STRING, "print the version and exit");
  std::string sources_help = "capture source:";
  for (const auto& u : capture::FrameSourceRegistry::instance().usages()) sources_help += "\n  " + u;
  app.add_option("--source", o.source, sources_help)->capture_default_str();
  app.add_option("--listen", listen,
                 std::string("control and stream address, repeatable (every one is served at once): "
                             "tcp://HOST:PORT (port 0: any free port)") +
                     (device::built_with_usb()
                          ? "; usb or usb:FFS_DIR[?udc=NAME|auto|none&gadget=DIR]: the USB gadget function "
                            "set up by depthcue-usb-gadget.sh (docs/USB.md)"
                          : " (this build has no USB support)") +
                     " [default: " + o.listen + "]");
  app.add_option("--config-dir", o.config_dir, "folder of config.json and its last-good copy (created if missing)")
      ->capture_default_str();
  app.add_flag("--no-config", no_config, "do not load or save a configuration (defaults only)");
  app.add_option("--credentials-file", credentials_file,
                 "the credentials this device accepts, mode 0600, written by `depthcue-ctl credentials create` and "
                 "re-read when it changes [default: CONFIG_DIR/credentials; none with --no-config]");
  app.add_flag("--allow-unauthenticated", allow_unauthenticated,
               "let every connection on every listener change and save the configuration without credentials "
               "(by default only loopback listeners are open)");
  app.add_flag("--require-credentials", require_credentials,
               "need credentials on loopback listeners too (by default they are open)");
  app.add_option("--calibration", o.calibration_file,
                 "stereo calibration installed at start over the saved one: OpenCV YAML/XML, KITTI "
                 "calib_cam_to_cam.txt or Middlebury calib.txt (docs/DEVICE.md, \"Calibration\")");
  app.add_option("--backend", backend, "depth-cue backend: cpu, cuda or auto")->capture_default_str();
  o.stereo = "auto";
  app.add_option("--stereo", o.stereo,
                 "stereo matcher: auto (cuda where a GPU is usable, else opencv, else reference), cuda, opencv, "
                 "reference, or none (the source's ground truth)")
      ->capture_default_str();
  app.add_option("--size", size, "frame size WxH of the synthetic and test-pattern sources")->capture_default_str();
  app.add_option("--fps", o.source_options.fps, "frame rate of the source, (0, 1000]")->capture_default_str();
  app.add_option("--seed", o.source_options.seed, "scene seed of the synthetic source")->capture_default_str();
  app.add_flag("--still", o.source_options.still, "freeze the scene's motion (every frame identical)");
  app.add_flag("--unrectified", o.source_options.unrectified,
               "synthetic source only: deliver the raw pair of an unrectified rig (lens distortion, relative "
               "rotation, vertical offset) and install the calibration it writes (docs/SIMULATION.md; needs OpenCV)");
  app.add_flag("--pushed-box", o.source_options.pushed_box,
               "synthetic source only: a box slides into the lower middle of the picture at 7 m and is pushed to "
               "3 m (the nearest obstacle for focus mode nearest; docs/SIMULATION.md)");
  app.add_flag("--calibration-board", o.source_options.calibration_board,
               "synthetic source with --unrectified only: a chessboard held in front of the rig at a new pose every "
               "14 frames, for depthcue-ctl calibrate (docs/FIELD.md)");
  app.add_option("--discovery-port", discovery, "UDP discovery port, 0 = any free port, off = no discovery")
      ->capture_default_str();
  app.add_option("--heartbeat-ms", heartbeat_ms, "heartbeat interval, [100, 60000] ms")->capture_default_str();
  app.add_option("--idle-timeout-ms", idle_ms, "close a connection after this long without a byte, [500, 600000] ms")
      ->capture_default_str();
  app.add_option("--frame-deadline-ms", deadline_ms,
                 "per-frame deadline of the enhancement from exposure, [0, 10000] ms: a frame not enhanced by "
                 "then goes out as the plain picture (0 = no deadline; docs/DEVICE.md, \"Frame deadline\")")
      ->capture_default_str();
  app.add_option("--name", o.identity.name, "device name in the identity (default: the host name)");
  app.add_option("--serial", o.identity.serial, "serial number in the identity (default: derived from the host name)");
  app.add_option("--ready-file", ready_file,
                 "when listening, write {\"control_uri\": ..., \"control_uris\": [...], \"discovery_port\": ..., \"pid\": ...} here");
  app.add_option("--web", web,
                 "serve the set-up page (docs/SETUP_PAGE.md) at tcp://HOST:PORT (port 0: any free port); off by "
                 "default; on a non-loopback HOST its peers log in with the device's credentials (viewer: view, "
                 "installer: change; docs/SECURITY.md) unless --allow-unauthenticated");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  spdlog::set_default_logger(spdlog::stderr_color_mt("depthcued"));
  // Escaped: text a peer sent (a refused path, a client name) cannot start a log line of its own.
  spdlog::set_formatter(device::make_escaping_formatter("%Y-%m-%d %H:%M:%S.%e %^%l%$ %v"));
  spdlog::set_level(spdlog::level::from_str(log_level));

  auto usage = [&](const std::string& msg) {
    std::fprintf(stderr, "depthcued: %s\n", msg.c_str());
    return 2;
  };
  if (Status s = parse_backend(backend, &o.backend); !s.is_ok()) return usage("--backend: " + s.message());
  {
    int w = 0, h = 0;
    char x = 0;
    if (std::sscanf(size.c_str(), "%d%c%d", &w, &x, &h) != 3 || (x != 'x' && x != 'X') || w <= 0 || h <= 0)
      return usage("--size '" + size + "' is not WIDTHxHEIGHT");
    o.source_options.width = w;
    o.source_options.height = h;
  }
  if (o.source_options.calibration_board && !o.source_options.unrectified)
    return usage("--calibration-board needs --unrectified (a calibration is made from the raw pair)");
  if (o.source_options.unrectified || o.source_options.pushed_box) {
    capture::SourceSpec spec;
    const char* flag = o.source_options.unrectified ? "--unrectified" : "--pushed-box";
    if (capture::parse_source_spec(o.source, &spec).is_ok() && spec.kind != "synthetic")
      return usage(std::string(flag) + ": only the synthetic source has " +
                   (o.source_options.unrectified ? "an unrectified mode" : "the pushed box") + " (--source is '" +
                   o.source + "')");
  }
  if (discovery == "off") {
    o.discovery_port = -1;
  } else {
    char* end = nullptr;
    const long p = std::strtol(discovery.c_str(), &end, 10);
    if (*end || p < 0 || p > 65535) return usage("--discovery-port '" + discovery + "' is not a port or off");
    o.discovery_port = static_cast<int>(p);
  }
  if (heartbeat_ms < 100 || heartbeat_ms > 60000) return usage("--heartbeat-ms is out of range [100, 60000]");
  if (idle_ms < 500 || idle_ms > 600000) return usage("--idle-timeout-ms is out of range [500, 600000]");
  if (idle_ms <= heartbeat_ms) return usage("--idle-timeout-ms must be longer than --heartbeat-ms");
  if (deadline_ms < 0 || deadline_ms > 10000) return usage("--frame-deadline-ms is out of range [0, 10000]");
  o.frame_loop.deadline = std::chrono::milliseconds(deadline_ms);
  o.server.heartbeat_interval = std::chrono::milliseconds(heartbeat_ms);
  o.server.idle_timeout = std::chrono::milliseconds(idle_ms);
  o.server.send_stall_timeout = std::chrono::milliseconds(idle_ms);
  if (!listen.empty()) {
    o.listen = listen.front();
    o.also_listen.assign(listen.begin() + 1, listen.end());
  }
  for (const auto& l : listen) {
    if (Status s = device::check_listen_address(l); !s.is_ok()) return usage("--listen: " + s.message());
  }
  if (allow_unauthenticated && require_credentials)
    return usage("--allow-unauthenticated and --require-credentials contradict each other");
  o.server.access = allow_unauthenticated ? device::AccessPolicy::kOpen
                    : require_credentials ? device::AccessPolicy::kRequired
                                          : device::AccessPolicy::kOpenOnLoopback;
  // The set-up page works through a control connection of its own, on a private
  // loopback listener: loopback HTTP gets what a loopback control client gets.
  std::string web_host;
  if (!web.empty()) {
#ifdef DEPTHCUE_WITH_WEB
    int web_port = 0;
    if (Status s = web::parse_web_address(web, &web_host, &web_port); !s.is_ok()) return usage("--web: " + s.message());
    // The page works through a private loopback control listener, which
    // --require-credentials would close to the page's own connection too.
    if (require_credentials)
      return usage("--web: the set-up page's own control connection is on a loopback listener, which "
                   "--require-credentials closes: serve the page on a network address instead (its peers log in "
                   "with the device's credentials; docs/SECURITY.md)");
    o.also_listen.push_back("tcp://127.0.0.1:0");
#else
    return usage("--web: this build has no set-up page (cpp-httplib was not found)");
#endif
  }
  if (credentials_file.empty() && !no_config) credentials_file = o.config_dir + "/credentials";
  o.credentials_file = credentials_file;
  if (no_config) {
    o.config_dir.clear();
  } else {
    std::string why;
    if (!make_dirs(o.config_dir, &why)) return fail("--config-dir: cannot create " + why);
  }

  spdlog::info("depthcued {} (protocol {}), source {}, backend {}, stereo {}", protocol::kSoftwareVersion,
               protocol::version_string(protocol::kProtocolMajor, protocol::kProtocolMinor), o.source, backend,
               o.stereo);
  device::SystemdNotifier notifier;
  if (notifier.wanted_but_unavailable())
    spdlog::warn("NOTIFY_SOCKET is set, but this build has no libsystemd: the service manager is not told that "
                 "depthcued is ready (a Type=notify unit times out) and gets no watchdog pings");
  notifier.status("starting");
  Status s;
  auto svc = device::Service::create(o, nullptr, &s);
  if (!svc) return fail("cannot create the service: " + s.message());
  for (const auto& n : svc->notes()) spdlog::info("{}", n);
  if (o.config_dir.empty()) spdlog::info("no config folder: the configuration is not saved");
  const std::size_t notes_before = svc->notes().size();
  s = svc->start();
  if (!s.is_ok()) return fail("cannot start: " + s.message());
  for (std::size_t i = notes_before; i < svc->notes().size(); ++i) spdlog::info("{}", svc->notes()[i]);
  if (allow_unauthenticated)
    spdlog::warn("--allow-unauthenticated: ANY PEER THAT REACHES {} CAN CHANGE, SAVE AND RESET THE CONFIGURATION "
                 "WITHOUT CREDENTIALS",
                 [&] {
                   std::string all;
                   for (const auto& l : svc->listeners()) all += (all.empty() ? "" : ", ") + l;
                   return all;
                 }());
#ifdef DEPTHCUE_WITH_WEB
  std::unique_ptr<web::WebServer> page;
  if (!web.empty()) {
    web::WebOptions wo;
    wo.address = web;
    // As a control listener's access: a loopback address is open, a network one
    // needs a log-in with the device's credentials (unless --allow-unauthenticated).
    wo.login_required = !allow_unauthenticated && !web::is_loopback_host(web_host);
    wo.credentials_file = credentials_file;
    wo.device_uri = svc->control_uris().back();
    page = web::WebServer::start(wo, &s);
    if (!page) {
      svc->stop();
      return fail("cannot start the set-up page: " + s.message());
    }
    spdlog::info("set-up page at {}", page->url());
  }
#endif
  const auto info = svc->info();
  std::string serving;
  for (const auto& l : svc->listeners()) serving += (serving.empty() ? "" : ", ") + l;
  spdlog::info("serving {} ({} {}, serial {}); discovery {}", serving, info.identity.model, info.source,
               info.identity.serial,
               svc->discovery_port() == 0 ? std::string("off") : "udp port " + std::to_string(svc->discovery_port()));
  if (!ready_file.empty()) {
    // How a client on this machine reaches each listener (a wildcard address as loopback).
    std::vector<std::string> uris;
    for (const auto& u : svc->control_uris()) {
      protocol::TcpEndpoint ep;
      if (protocol::parse_tcp_uri(u, &ep, true).is_ok() && (ep.host == "0.0.0.0" || ep.host == "::")) {
        ep.host = ep.host == "::" ? "::1" : "127.0.0.1";
        uris.push_back(ep.uri());
      } else {
        uris.push_back(u);
      }
    }
    std::string list;
    for (const auto& u : uris) list += std::string(list.empty() ? "" : ", ") + "\"" + u + "\"";
    const std::string json = "{\"control_uri\": \"" + uris.front() + "\", \"control_uris\": [" + list +
                             "], \"discovery_port\": " + std::to_string(svc->discovery_port()) +
                             ", \"pid\": " + std::to_string(::getpid()) +
#ifdef DEPTHCUE_WITH_WEB
                             (page ? ", \"web_url\": \"" + page->url() + "\"" : std::string()) +
#endif
                             "}\n";
    if (Status w = device::write_file_durably(ready_file, json); !w.is_ok())
      spdlog::warn("--ready-file: {}", w.message());
  }

  int sig = 0;
  if (notifier.enabled()) {
    // READY=1 once the first frame is out, or the camera is found missing (the
    // service then serves and waits for it). A frame loop that hangs before either
    // never says ready, and the manager's start timeout restarts it.
    notifier.status("serving " + serving + "; waiting for the first frame");
    const timespec step{0, 20 * 1000 * 1000};
    while (sig <= 0) {
      const device::FrameLoopProgress p = svc->frame_loop_progress();
      if (p.frames_published > 0 || !p.camera_connected) break;
      sig = sigtimedwait(&sigs, nullptr, &step);
    }
    if (sig <= 0) {
      const device::FrameLoopProgress p = svc->frame_loop_progress();
      notifier.ready("serving " + serving + "; " + device::SystemdNotifier::describe(p, std::chrono::hours(1)));
      spdlog::info("service manager told: ready ({})", p.frames_published > 0 ? "first frame out" : "camera missing");
      notifier.start_watchdog([&svc] { return svc->frame_loop_progress(); }, "serving " + serving);
      sig = 0;
    }
  }
  if (sig <= 0) sigwait(&sigs, &sig);
  spdlog::info("{}: stopping", sig == SIGTERM ? "SIGTERM" : "SIGINT");
  notifier.stopping(std::string("stopping (") + (sig == SIGTERM ? "SIGTERM" : "SIGINT") + ")");
#ifdef DEPTHCUE_WITH_WEB
  if (page) page->stop();
#endif
  svc->stop();
  // The ready file says a device is listening: no longer true.
  if (!ready_file.empty()) ::unlink(ready_file.c_str());
  spdlog::info("stopped");
  return 0;
}
