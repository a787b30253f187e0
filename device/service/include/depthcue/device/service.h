// depthcue: the device service (`depthcued`, docs/DEVICE.md): the frame loop, the
// configuration, the control and stream server, discovery and statistics, as one
// object that the daemon's main() and the tests start and stop.
//
// States: Created -> start() -> Running -> stop() -> Stopped. stop() is prompt
// (every thread wakes at once; a client that does not read is cut off after one
// second) and idempotent.
//
// Thread-safety: start()/stop() from one thread; the accessors are thread-safe.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "depthcue/device/config_store.h"
#include "depthcue/device/control_server.h"
#include "depthcue/device/frame_loop.h"
#include "depthcue/device/frame_processor.h"
#include "depthcue/capture/frame_source.h"
#include "depthcue/device/statistics.h"
#include "depthcue/device/stream_hub.h"
#include "depthcue/pipeline.h"
#include "depthcue/protocol/discovery.h"
#include "depthcue/protocol/types.h"

namespace depthcue::device {

struct ServiceOptions {
  /// tcp://HOST:PORT (port 0 = any free port), or a USB gadget function: usb,
  /// usb:FFS_DIR[?udc=NAME|auto|none&gadget=DIR] (docs/USB.md; needs a build with USB).
  std::string listen = "tcp://0.0.0.0:7530";
  /// More listen addresses served at the same time, each as `listen` (e.g. usb
  /// beside tcp://0.0.0.0:7530). Clients of every listener see one device.
  std::vector<std::string> also_listen;
  std::string config_dir;                     ///< empty: no persistence
  /// The credentials the device accepts (protocol/auth.h's format, mode 0600;
  /// re-read when it changes). Empty: none (nobody can authenticate). A file
  /// that exists but others may read, or that does not parse, fails create();
  /// a missing one is only noted. Who needs credentials: server.access.
  std::string credentials_file;
  /// A calibration file (stereo::read_calibration_file) installed at start over
  /// the saved calibration (not saved by itself); empty: the saved one, or, for an
  /// unrectified source, the source's own SourceInfo::calibration_file. A file
  /// that does not read or does not fit the camera fails create().
  std::string calibration_file;
  std::string source = "synthetic";           ///< a FrameSourceRegistry spec
  capture::SourceOptions source_options;
  Backend backend = Backend::kAuto;
  /// The stereo matcher: "none" (use the source's ground truth), or a
  /// depthcue_stereo backend: "opencv", "reference", "cuda".
  std::string stereo = "none";
  int discovery_port = 7531;                  ///< UDP; 0 = any free port; -1 = no discovery
  ServerOptions server;
  FrameLoopOptions frame_loop;
  protocol::DeviceIdentity identity;          ///< empty fields get defaults (model from the source, serial from the host)
  /// Tests: wraps the processor factory the options choose (e.g. to hold the
  /// processor back and see the cold-start plain picture). Null: none.
  std::function<ProcessorFactory(ProcessorFactory)> wrap_processors;
};

class Service : public RequestHandler {
 public:
  /// Builds the source (unless `source` is given: tests inject their own), the
  /// pipeline and the stereo step; loads the configuration. Null with *status
  /// on failure (unknown source, CUDA asked for and missing, ...).
  static std::unique_ptr<Service> create(const ServiceOptions& options, std::unique_ptr<capture::FrameSource> source,
                                         Status* status);
  ~Service() override;

  /// Listens (every listen address; any that fails fails the start), starts
  /// discovery (for the first TCP listener; none without one) and the frame loop.
  /// A source that does not start is not an error here (it is retried; clients
  /// see camera_lost). A USB function gets the identity's serial number as its
  /// USB serial (usb://serial/SERIAL finds it).
  Status start();
  void stop();
  /// Tests: the processor's next frame fails as a device fault does (on the GPU
  /// path a trapping kernel); the service falls back to the plain picture and
  /// re-initialises (docs/DEVICE.md, "GPU faults").
  void inject_processing_fault();
  /// Tests: every enhancement from the next frame on waits `enhancement` first (a
  /// stalled pipeline: the fail-safe sends plain pictures past the deadline), and
  /// every encoding `encode` (a slow encoder: frames reach clients late); 0 = none.
  void inject_delays(std::chrono::milliseconds enhancement, std::chrono::milliseconds encode);

  /// The first TCP listener's bound address (host "" and port 0 when none).
  protocol::TcpEndpoint endpoint() const;
  /// How clients reach each listener, in order: "tcp://127.0.0.1:7530" (the bound
  /// address), "usb://serial/SIM-0042" (the host's form of a USB listener).
  const std::vector<std::string>& control_uris() const { return control_uris_; }
  /// The listeners as the server describes them (for the log).
  std::vector<std::string> listeners() const;
  std::uint16_t discovery_port() const;
  protocol::DeviceInfo info() const;
  protocol::Statistics statistics() const;
  /// The frame loop's threads' progress, for the service manager's watchdog
  /// (FrameLoopProgress; `running` false before start() and after stop()).
  FrameLoopProgress frame_loop_progress() const;
  ConfigStore& config() { return config_; }
  /// One line per notable fact of the start-up (backend fallback, config origin), for the log.
  const std::vector<std::string>& notes() const { return notes_; }

  void handle(const v1::Request& request, Connection& connection, v1::Response* response) override;

 private:
  Service(const ServiceOptions& options);
  ServiceOptions options_;
  ConfigStore config_;
  StreamHub hub_;
  StatisticsCollector stats_;
  std::unique_ptr<FrameLoop> loop_;
  std::unique_ptr<ControlServer> server_;
  std::unique_ptr<protocol::DiscoveryResponder> discovery_;
  HandshakeInfo handshake_;
  capture::SourceInfo source_info_;
  std::string backend_name_;
  std::vector<std::string> notes_;
  std::vector<std::string> control_uris_;
  protocol::TcpEndpoint tcp_endpoint_;  // the first TCP listener's
  bool started_ = false;
  bool stopped_ = false;
};

/// True for "usb" and "usb:..." (not "usb://...", the host's form).
bool is_usb_listen_address(const std::string& spec);
/// Checks a listen address without opening anything: kInvalidArgument naming
/// the text and the fault; kUnavailable for a USB address in a build without
/// USB support (no linux/usb/functionfs.h).
Status check_listen_address(const std::string& spec);
/// Whether this build can listen on USB (device/usb linked in).
bool built_with_usb();

/// The identity defaults: model "depthcue-sim" for simulated and test sources,
/// serial "SIM-" + 8 hex digits derived from the host name, name = host name.
protocol::DeviceIdentity default_identity(const capture::SourceInfo& source);

}  // namespace depthcue::device
