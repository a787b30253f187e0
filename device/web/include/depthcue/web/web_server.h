// depthcue: the set-up page of depthcued (docs/SETUP_PAGE.md): an embedded HTTP
// server (cpp-httplib) with a JSON API, MJPEG streams and one static page.
//
// It is a client of the device like depthcue-ctl: every request goes to the
// service through the host SDK over a loopback control connection, so the
// validation, the generations, the refusal texts and the roles are the
// protocol's own (nothing is checked or generated twice).
//
// Thread-safety: start()/stop() from one thread; requests run on the HTTP
// server's worker threads.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "depthcue/status.h"

namespace depthcue::web {

struct WebOptions {
  /// Where to serve: tcp://HOST:PORT (port 0: any free port).
  std::string address;
  /// The control connection the page works through (a loopback tcp:// listener
  /// of the same service).
  std::string device_uri;
  /// The most MJPEG streams served at once (each holds a worker thread).
  int max_streams = 8;
  /// The largest request body accepted (a configuration upload), bytes.
  std::size_t max_body_bytes = 256 * 1024;
  /// Roles for HTTP peers (docs/SECURITY.md, "The set-up page"). false: every
  /// peer is an installer (a loopback address, or --allow-unauthenticated).
  /// true: a peer has no role until it logs in with a credential of the device's
  /// store (the protocol's HMAC challenge-response, done by the page's script:
  /// POST /api/login/challenge, then /api/login); viewing needs a viewer's,
  /// changing an installer's.
  bool login_required = false;
  /// The device's credential store (protocol/auth.h's format, mode 0600), re-read
  /// when it changes.
  std::string credentials_file;
  /// A log-in's session ends after this long without a request, [10, 86400] s.
  int session_idle_s = 1800;
};

/// Parses tcp://HOST:PORT into host and port (kInvalidArgument naming the text).
Status parse_web_address(const std::string& spec, std::string* host, int* port);
/// 127.0.0.0/8, ::1 and "localhost".
bool is_loopback_host(const std::string& host);

class WebServer {
 public:
  /// Connects to options.device_uri and starts listening; null with *status when
  /// either fails.
  static std::unique_ptr<WebServer> start(const WebOptions& options, Status* status);
  ~WebServer();
  /// Ends the streams, stops listening and closes the control connection. Idempotent.
  void stop();
  /// "http://HOST:PORT/" with the port actually bound.
  std::string url() const;

  struct Impl;

 private:
  explicit WebServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace depthcue::web
