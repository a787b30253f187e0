// depthcue-camera-bench: a headless host-SDK client that measures a running
// depthcued end to end (docs/BENCHMARKS.md, "End-to-end camera").
//
//   depthcue-camera-bench --device tcp://127.0.0.1:7530 [--seconds 30] [--warmup-s 2]
//                         [--t0-unix-ns N] [--connect-timeout-s 30] [--codec jpeg|raw]
//                         [--raw-left] [--until-enhanced] [--json FILE]
//   depthcue-camera-bench --pick-port      # prints a free loopback TCP port, exits
//
// It dials the device until it answers (for up to --connect-timeout-s, counted
// from its own start, so that it can be started together with the daemon to
// measure cold start), subscribes to the enhanced stream (JPEG by default; with
// --raw-left the raw-left stream too, same codec) and receives for --warmup-s
// plus --seconds from the first frame that carries depth cues (FrameMeta::plain
// false; the first frame at all where this build's protocol has no such field,
// or where none comes within --first-frame-timeout-s). It writes one JSON report:
// per stream the frames received, the window's fps, the gaps in capture_sequence
// and output_sequence, the client-side latency (receive time minus
// capture_time_unix_ns: the same host and clock), each device stage from the
// frame headers, payload sizes; the times from --t0-unix-ns (the moment the
// caller launched depthcued) to the connection, the first frame and the first
// frame with depth cues; and the device's statistics at the end.
//
// Exit status: 0 done; 2 a bad command line or address; 3 the device could not
// be reached within --connect-timeout-s, or refused us (the protocol version);
// 4 no frame arrived (within --first-frame-timeout-s), or none in the window;
// 1 otherwise (a refused subscription, the report not written). The report is
// written in every case after the command line parsed, with "ok" and "error".
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "camera_report.h"
#include "depthcue/host/device.h"
#include "depthcue/protocol/adapter.h"
#include "depthcue/version.h"

namespace {

using namespace depthcue;
using camera_bench::Json;
using std::chrono::milliseconds;

constexpr int kOk = 0, kOther = 1, kUsage = 2, kUnreachable = 3, kNoFrames = 4;

std::int64_t unix_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

double ms_between(std::int64_t from_ns, std::int64_t to_ns) { return static_cast<double>(to_ns - from_ns) / 1e6; }

/// "2.5 s"
std::string seconds_text(double s) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%g s", s);
  return buf;
}

/// A free TCP port on loopback (bound and released; the caller uses it at once).
int pick_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  int port = -1;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0)
    port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

/// One subscription and its tally (filled on the subscription's delivery thread).
struct Stream {
  std::string name;
  std::unique_ptr<host::Subscription> sub;
  camera_bench::StreamTally tally;
};

struct Report {
  Json j;
  std::string path;
  bool write(int rc, const std::string& error) {
    j["ok"] = rc == kOk;
    j["exit_status"] = rc;
    j["error"] = error;
    const std::string text = j.dump(1) + "\n";
    if (path == "-") {
      std::fwrite(text.data(), 1, text.size(), stdout);
      std::fflush(stdout);
      return true;
    }
    const std::string tmp = path + ".tmp";
    {
      std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
      if (!f || !(f << text) || !f.flush()) return false;
    }
    return std::rename(tmp.c_str(), path.c_str()) == 0;
  }
};

}  // namespace

int main(int argc, char** argv) {
  const std::int64_t start_ns = unix_now_ns();
  const auto start_steady = std::chrono::steady_clock::now();
  std::string uri;
  if (const char* d = std::getenv("DEPTHCUE_DEVICE"); d && *d) uri = d;
  else uri = "tcp://127.0.0.1:7530";
  double seconds = 30, warmup_s = 2, connect_timeout_s = 30, first_frame_timeout_s = 120;
  std::int64_t t0_ns = 0;
  std::string codec_name = "jpeg", json_path = "-", client_name = "depthcue-camera-bench";
  int jpeg_quality = 0, queue_depth = 4;
  bool raw_left = false, until_enhanced = false, want_port = false;

  CLI::App app{"depthcue-camera-bench: a headless host-SDK client that measures a running depthcued end to end"};
  app.set_version_flag("--version", std::string("depthcue-camera-bench ") + DEPTHCUE_VERSION_STRING,
                       "print the version and exit");
  app.add_option("--device", uri, "the device's address (default $DEPTHCUE_DEVICE, else tcp://127.0.0.1:7530)")
      ->capture_default_str();
  app.add_option("--seconds", seconds, "measured window after the warm-up, s")->capture_default_str();
  app.add_option("--warmup-s", warmup_s, "frames of the first this many seconds are not measured")
      ->capture_default_str();
  app.add_option("--t0-unix-ns", t0_ns, "when the caller launched depthcued (system clock, ns); default: this "
                                        "program's own start");
  app.add_option("--connect-timeout-s", connect_timeout_s, "keep dialling for this long from this program's start")
      ->capture_default_str();
  app.add_option("--first-frame-timeout-s", first_frame_timeout_s,
                 "fail when no frame arrived this long after connecting; also how long to wait for the first frame "
                 "with depth cues before measuring from the first frame")
      ->capture_default_str();
  app.add_option("--codec", codec_name, "jpeg or raw")->capture_default_str();
  app.add_option("--jpeg-quality", jpeg_quality, "[1, 100]; 0 = the device's default");
  app.add_option("--queue-depth", queue_depth, "the device's queue for each subscription, [1, 16]")
      ->capture_default_str();
  app.add_flag("--raw-left", raw_left, "also subscribe to the raw-left stream (the camera image)");
  app.add_flag("--until-enhanced", until_enhanced,
               "stop at the first frame with depth cues (a cold-start measurement; no window)");
  app.add_option("--json", json_path, "the report's file, - = stdout")->capture_default_str();
  app.add_option("--client-name", client_name, "the name the device logs")->capture_default_str();
  app.add_flag("--pick-port", want_port, "print a free loopback TCP port and exit");
  CLI11_PARSE(app, argc, argv);

  if (want_port) {
    const int p = pick_port();
    if (p <= 0) {
      std::fprintf(stderr, "depthcue-camera-bench: --pick-port: no free loopback port\n");
      return kOther;
    }
    std::printf("%d\n", p);
    return kOk;
  }
  auto usage = [](const std::string& m) {
    std::fprintf(stderr, "depthcue-camera-bench: %s\n", m.c_str());
    return kUsage;
  };
  if (!(seconds >= 0) || !(warmup_s >= 0)) return usage("--seconds and --warmup-s must be >= 0");
  if (!(connect_timeout_s > 0) || !(first_frame_timeout_s > 0))
    return usage("--connect-timeout-s and --first-frame-timeout-s must be > 0");
  protocol::Codec codec;
  if (Status s = protocol::parse_codec(codec_name, &codec); !s.is_ok()) return usage("--codec: " + s.message());
  const bool t0_given = t0_ns != 0;
  if (!t0_given) t0_ns = start_ns;

  Report report;
  report.path = json_path;
  Json& j = report.j;
  j["tool"] = "depthcue-camera-bench";
  j["device_uri"] = uri;
  j["t0_unix_ns"] = t0_ns;
  j["t0_from"] = t0_given ? "--t0-unix-ns" : "own start";
  j["start_unix_ns"] = start_ns;
  j["start_after_t0_ms"] = ms_between(t0_ns, start_ns);
  j["options"] = {{"seconds", seconds},   {"warmup_s", warmup_s},     {"codec", codec_name},
                  {"raw_left", raw_left}, {"queue_depth", queue_depth}, {"until_enhanced", until_enhanced}};
  j["plain_field_known"] = camera_bench::plain_field_known();
  auto finish = [&](int rc, const std::string& error) {
    if (!error.empty()) std::fprintf(stderr, "depthcue-camera-bench: %s\n", error.c_str());
    if (!report.write(rc, error)) {
      std::fprintf(stderr, "depthcue-camera-bench: cannot write the report %s\n", json_path.c_str());
      return rc == kOk ? kOther : rc;
    }
    return rc;
  };

  // --- connect, retrying until the deadline (the daemon may not listen yet) ---
  host::ConnectOptions co;
  co.client_name = client_name;
  co.request_timeout = milliseconds(10000);
  const auto connect_deadline = start_steady + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                   std::chrono::duration<double>(connect_timeout_s));
  std::unique_ptr<host::Device> dev;
  Status st;
  int attempts = 0;
  for (;;) {
    const auto left = std::chrono::duration_cast<milliseconds>(connect_deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    co.connect_timeout = std::min(milliseconds(2000), std::max(left, milliseconds(50)));
    ++attempts;
    dev = host::Device::connect(uri, co, &st);
    if (dev) break;
    // Only "not there yet" is worth another try; a bad address or another
    // protocol version will not change.
    if (st.code() == StatusCode::kInvalidArgument) return finish(kUsage, "--device: " + st.message());
    if (st.code() != StatusCode::kUnavailable && st.code() != StatusCode::kTimeout &&
        st.code() != StatusCode::kIoError)
      return finish(kUnreachable, "cannot connect to " + uri + ": " + st.to_string());
    std::this_thread::sleep_for(milliseconds(20));
  }
  const std::int64_t connected_ns = unix_now_ns();
  j["connect"] = {{"attempts", attempts},
                  {"connected", dev != nullptr},
                  {"after_start_ms", ms_between(start_ns, connected_ns)},
                  {"after_t0_ms", ms_between(t0_ns, connected_ns)}};
  if (!dev) {
    return finish(kUnreachable, "cannot connect to " + uri + " within " + seconds_text(connect_timeout_s) + " (" +
                                    std::to_string(attempts) + " attempts): " + st.to_string());
  }
  const protocol::DeviceInfo info = dev->info();
  j["device"] = Json::parse(protocol::to_json(info), nullptr, false);
  if (codec == protocol::Codec::kJpeg && !info.capabilities.has_codec(protocol::Codec::kJpeg))
    return finish(kOther, "the device offers no JPEG (a build without libjpeg-turbo): use --codec raw");

  // --- subscribe (callback mode: the receive time is the SDK's, our thread only waits) ---
  std::mutex mu;
  std::condition_variable cv;
  std::vector<std::unique_ptr<Stream>> streams;
  auto add_stream = [&](protocol::StreamKind kind) -> Status {
    auto s = std::make_unique<Stream>();
    s->name = protocol::to_string(kind);
    if (kind == protocol::StreamKind::kRawLeft) s->name = "raw_left";
    protocol::SubscribeOptions o;
    o.stream = kind;
    o.codec = codec;
    o.jpeg_quality = jpeg_quality;
    o.queue_depth = queue_depth;
    Stream* raw = s.get();
    Status e;
    s->sub = dev->subscribe(
        o,
        [&, raw](const host::Frame& f) {
          {
            std::lock_guard<std::mutex> l(mu);
            raw->tally.add(f.meta, f.receive_time_unix_ns, f.payload.size());
          }
          cv.notify_all();
        },
        &e);
    if (!s->sub) return Status(e.code(), "subscribe " + s->name + ": " + e.message());
    streams.push_back(std::move(s));
    return Status();
  };
  if (Status e = add_stream(protocol::StreamKind::kEnhanced); !e.is_ok()) return finish(kOther, e.message());
  if (raw_left)
    if (Status e = add_stream(protocol::StreamKind::kRawLeft); !e.is_ok()) return finish(kOther, e.message());
  camera_bench::StreamTally& enh = streams.front()->tally;

  // --- wait: the first frame, the first frame with depth cues, then the window ---
  const auto secs = [](double s) {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(s)).count();
  };
  const std::int64_t first_frame_deadline = connected_ns + secs(first_frame_timeout_s);
  std::string anchor_kind;
  std::optional<std::int64_t> anchor_ns;
  std::int64_t end_ns = 0;
  int rc = kOk;
  std::string error;
  {
    std::unique_lock<std::mutex> l(mu);
    for (;;) {
      cv.wait_for(l, milliseconds(20));
      const std::int64_t now = unix_now_ns();
      if (!anchor_ns) {
        if (enh.first_enhanced_receive_ns()) {
          anchor_ns = enh.first_enhanced_receive_ns();
          anchor_kind = "first frame with depth cues";
        } else if (enh.first_receive_ns() && (!camera_bench::plain_field_known() || now >= first_frame_deadline)) {
          anchor_ns = enh.first_receive_ns();
          anchor_kind = camera_bench::plain_field_known() ? "first frame (no frame with depth cues in time)"
                                                           : "first frame (this build has no FrameMeta::plain)";
        } else if (now >= first_frame_deadline) {
          rc = kNoFrames;
          error = "no frame from " + uri + " within " + seconds_text(first_frame_timeout_s) + " of connecting";
          end_ns = now;
          break;
        }
        if (anchor_ns && until_enhanced) {
          end_ns = now;
          break;
        }
      }
      if (anchor_ns && now >= *anchor_ns + secs(warmup_s + seconds)) {
        end_ns = *anchor_ns + secs(warmup_s + seconds);
        break;
      }
      if (dev->state() == host::ConnectionState::kFailed) {
        rc = kUnreachable;
        error = "connection to " + uri + " failed: " + dev->last_error();
        end_ns = now;
        break;
      }
      if (streams.front()->sub->ended()) {
        rc = kNoFrames;
        error = "the device ended the enhanced stream";
        end_ns = now;
        break;
      }
    }
  }

  // --- the device's own view, then the report ---
  protocol::Statistics stats;
  if (Status e = dev->get_statistics(&stats); e.is_ok())
    j["statistics"] = Json::parse(protocol::to_json(stats), nullptr, false);
  else
    j["statistics_error"] = e.to_string();
  for (auto& s : streams) s->sub->cancel();  // no callback runs after this
  j["reconnects"] = dev->reconnects();
  j["last_connection_error"] = dev->last_error();

  auto since_t0 = [&](const std::optional<std::int64_t>& ns) -> Json {
    return ns ? Json(ms_between(t0_ns, *ns)) : Json(nullptr);
  };
  j["first_frame_after_t0_ms"] = since_t0(enh.first_receive_ns());
  j["first_enhanced_frame_after_t0_ms"] = since_t0(enh.first_enhanced_receive_ns());
  j["window_anchor"] = anchor_kind;
  const std::int64_t window_start = std::min(anchor_ns ? *anchor_ns + secs(warmup_s) : end_ns, end_ns);
  j["streams"] = Json::object();
  {
    std::lock_guard<std::mutex> l(mu);
    for (auto& s : streams)
      j["streams"][s->name] = s->tally.to_json(window_start, end_ns + 1, s->sub->dropped_on_host());
  }

  const Json& w = j["streams"]["enhanced"]["window"];
  if (rc == kOk && !until_enhanced && w["frames"].get<std::size_t>() == 0) {
    rc = kNoFrames;
    error = "no frame in the measured window";
  }
  if (rc == kOk && until_enhanced && camera_bench::plain_field_known() && !enh.first_enhanced_receive_ns()) {
    rc = kNoFrames;
    error = "no frame with depth cues from " + uri + " within " + seconds_text(first_frame_timeout_s) +
            " of connecting (only plain pictures)";
  }
  // One line for a person (the report has the rest).
  const Json& e = j["streams"]["enhanced"];
  auto opt_ms = [](const Json& v) { return v.is_null() ? std::string("-") : std::to_string(v.get<double>()); };
  std::fprintf(stderr,
               "depthcue-camera-bench: enhanced %dx%d %s: %llu frames, window %llu frames in %.1f s = %.2f fps, "
               "lost %llu (capture gaps skip %llu), latency p50 %.2f p99 %.2f max %.2f ms; after t0: first frame "
               "%s ms, first with depth cues %s ms\n",
               e["width"].get<int>(), e["height"].get<int>(), e["codec"].get<std::string>().c_str(),
               e["frames_received"].get<unsigned long long>(), w["frames"].get<unsigned long long>(),
               w["seconds"].get<double>(), w["fps"].get<double>(), e["frames_lost"].get<unsigned long long>(),
               e["capture_sequence"]["missing"].get<unsigned long long>(), w["latency_ms"]["p50"].get<double>(),
               w["latency_ms"]["p99"].get<double>(), w["latency_ms"]["max"].get<double>(),
               opt_ms(j["first_frame_after_t0_ms"]).c_str(), opt_ms(j["first_enhanced_frame_after_t0_ms"]).c_str());
  streams.clear();
  dev.reset();
  return finish(rc, error);
}
