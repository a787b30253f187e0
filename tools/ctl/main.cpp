// depthcue-ctl: configure and inspect a depthcue camera from the command line
// (docs/DEVICE.md, "depthcue-ctl").
//
//   depthcue-ctl [--device tcp://HOST:PORT|usb://VID:PID|usb://serial/SERIAL] [--credentials FILE] [--json]
//                [--timeout-ms N] COMMAND ...
//
// Credentials (docs/SECURITY.md): --credentials FILE (or DEPTHCUE_CREDENTIALS=FILE)
// authenticates; `credentials create|rotate|revoke|list` provisions them: a
// client's file (--out) and the device's store (--store, the credentials file in
// depthcued's config folder), both written with mode 0600.
//
// Every command prints a result (JSON with --json) and exits 0, or prints one
// line "depthcue-ctl: COMMAND: reason" on stderr (and, with --json, an error
// object on stdout) and exits non-zero:
//   2 bad command line   3 device unreachable or lost   4 the device refused
//   5 local file error   1 anything else
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "depthcue/host/device.h"
#include "depthcue/host/frame_file.h"
#include "depthcue/io/file.h"
#include "depthcue/protocol/adapter.h"
#include "depthcue/protocol/auth.h"
#include "depthcue/protocol/discovery.h"
#include "depthcue/protocol/tcp.h"
#include "depthcue/stereo/calibration_file.h"
#if DEPTHCUE_CTL_WITH_CALIB
#include "depthcue/calib/stereo_calibrator.h"
#include "depthcue/stereo/calibration_cv.h"
#endif
#include "depthcue/version.h"

namespace {

using namespace depthcue;
using nlohmann::json;

enum Exit { kOk = 0, kOther = 1, kUsage = 2, kUnreachable = 3, kRefused = 4, kLocalFile = 5 };

struct Globals {
  std::string device;
  std::string credentials;  // a credentials file, or empty
  bool json = false;
  int timeout_ms = 5000;
  std::string command;
};
Globals g;

int fail(Exit code, const std::string& message, StatusCode status = StatusCode::kInternal) {
  std::fprintf(stderr, "depthcue-ctl: %s: %s\n", g.command.c_str(), message.c_str());
  if (g.json) {
    json e = {{"ok", false},
              {"command", g.command},
              {"error", {{"code", protocol::to_string(protocol::to_result(Status(status, "")).code)}, {"message", message}, {"exit", code}}}};
    std::printf("%s\n", e.dump().c_str());
  }
  return code;
}

// Classifies a failed request: the device is not there (any more), or it said no.
int fail_request(const host::Device& dev, const Status& s) {
  const bool gone = s.code() == StatusCode::kTimeout || dev.state() != host::ConnectionState::kConnected;
  return fail(gone ? kUnreachable : kRefused, s.message(), s.code());
}

void print_json(const json& j) { std::printf("%s\n", j.dump().c_str()); }
json parse(const std::string& s) { return json::parse(s); }

// The credentials of --credentials / DEPTHCUE_CREDENTIALS into `o`; a file that
// cannot be used is a local file error (exit 5).
bool take_credentials(host::ConnectOptions* o, int* rc) {
  if (g.credentials.empty()) return true;
  protocol::Credential c;
  Status s = protocol::read_credential_file(g.credentials, &c);
  if (!s.is_ok()) {
    *rc = fail(kLocalFile, "--credentials: " + s.message(), s.code());
    return false;
  }
  o->credentials = std::move(c);
  return true;
}

// A failed connect: refused credentials are the device's refusal (exit 4).
int fail_connect(const Status& s) {
  return fail(s.code() == StatusCode::kInvalidArgument  ? kUsage
              : s.code() == StatusCode::kPermissionDenied ? kRefused
                                                          : kUnreachable,
              s.message(), s.code());
}

std::unique_ptr<host::Device> connect_or_fail(int* rc) {
  host::ConnectOptions o;
  o.client_name = "depthcue-ctl";
  o.reconnect = false;
  o.connect_timeout = std::chrono::milliseconds(std::min(g.timeout_ms, 5000));
  o.request_timeout = std::chrono::milliseconds(g.timeout_ms);
  if (!take_credentials(&o, rc)) return nullptr;
  Status s;
  auto dev = host::Device::connect(g.device, o, &s);
  if (!dev) *rc = fail_connect(s);
  return dev;
}

// The value at a dotted path of the configuration's JSON, typed.
json json_at(const protocol::DeviceConfig& c, const std::string& path) {
  json j = parse(protocol::to_json(c, false));
  std::size_t start = 0;
  while (start < path.size()) {
    const auto dot = path.find('.', start);
    const std::string key = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (!j.is_object() || !j.contains(key)) return nullptr;  // an absent calibration
    j = j.at(key);
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return j;
}

std::string fmt_ms(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

// ---------------------------------------------------------------------------
int cmd_discover(int timeout_ms, const std::vector<std::string>& addresses, int port, bool usb_only) {
  std::vector<protocol::DiscoveredDevice> found;
  if (!usb_only) {
    Status s = protocol::discover(addresses, static_cast<std::uint16_t>(port), std::chrono::milliseconds(timeout_ms), &found);
    if (!s.is_ok()) return fail(s.code() == StatusCode::kInvalidArgument ? kUsage : kOther, s.message(), s.code());
  }
  // Cameras attached over USB (none probed with --address: those are network probes).
  std::vector<host::UsbCamera> usb;
  std::string usb_note;
  if (addresses.empty()) {
    Status u = host::list_usb_cameras(&usb);
    if (!u.is_ok()) {
      if (usb_only) return fail(kOther, u.message(), u.code());
      usb_note = u.message();
    }
  }
  if (g.json) {
    json ulist = json::array();
    for (const auto& c : usb)
      ulist.push_back({{"control_uri", c.uri},
                       {"vendor_id", c.vendor_id},
                       {"product_id", c.product_id},
                       {"serial", c.serial},
                       {"manufacturer", c.manufacturer},
                       {"product", c.product},
                       {"port", c.port_path},
                       {"speed", c.speed},
                       {"accessible", c.accessible},
                       {"open_error", c.open_error}});
    json list = json::array();
    for (const auto& d : found)
      list.push_back({{"model", d.identity.model},  // discovery tells no serial number or firmware (info does)
                      {"name", d.identity.name},
                      {"control_uri", d.control_uri},
                      {"protocol", protocol::version_string(d.protocol_major, d.protocol_minor)},
                      {"reply_from", d.reply_from}});
    json out = {{"ok", true}, {"devices", list}, {"usb_devices", ulist}};
    if (!usb_note.empty()) out["usb_note"] = usb_note;
    print_json(out);
  } else {
    if (found.empty() && !usb_only) std::printf("no device answered within %d ms\n", timeout_ms);
    for (const auto& d : found)
      std::printf("%s  %s  \"%s\"  protocol %s\n", d.control_uri.c_str(), d.identity.model.c_str(),
                  d.identity.name.c_str(), protocol::version_string(d.protocol_major, d.protocol_minor).c_str());
    if (addresses.empty() && usb.empty() && usb_note.empty()) std::printf("no depthcue camera attached over USB\n");
    for (const auto& c : usb)
      std::printf("%s  %s%s\n", c.uri.c_str(), c.description.c_str(),
                  c.accessible ? "" : ("  (cannot be opened: " + c.open_error + ")").c_str());
  }
  return kOk;
}

int cmd_info() {
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  protocol::DeviceInfo i;
  Status s = dev->get_info(&i);  // a connection without a role is refused, naming the role
  if (!s.is_ok()) return fail_request(*dev, s);
  if (g.json) {
    json j = parse(protocol::to_json(i));
    print_json({{"ok", true}, {"info", j}});
    return kOk;
  }
  std::printf("model:        %s\nserial:       %s\nname:         %s\nfirmware:     %s\nprotocol:     %s\n",
              i.identity.model.c_str(), i.identity.serial.c_str(), i.identity.name.c_str(),
              i.identity.firmware_version.c_str(), protocol::version_string(i.protocol_major, i.protocol_minor).c_str());
  std::printf("source:       %s%s\nsize:         %dx%d @ %.3g fps\nbackend:      %s\n", i.source.c_str(),
              i.source_is_test ? " (test source)" : "", i.width_px, i.height_px, i.nominal_fps, i.backend.c_str());
  std::printf("camera model: f = %.6g px, B = %.6g m (%s)\n", i.camera.focal_length_px, i.camera.baseline_m,
              i.camera_from_source ? "from the source" : (i.camera.calibrated ? "configured, calibrated" : "default pair"));
  std::string codecs, streams;
  for (auto c : i.capabilities.codecs) codecs += std::string(codecs.empty() ? "" : ", ") + protocol::to_string(c);
  for (auto s : i.capabilities.streams) streams += std::string(streams.empty() ? "" : ", ") + protocol::to_string(s);
  std::printf("streams:      %s\ncodecs:       %s\nconfig:       %s\n", streams.c_str(), codecs.c_str(),
              i.config_origin.c_str());
  return kOk;
}

int cmd_get(const std::string& key) {
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  protocol::DeviceConfig c;
  std::uint64_t gen = 0;
  Status s = dev->get_config(&c, &gen);
  if (!s.is_ok()) return fail_request(*dev, s);
  if (!key.empty() && !protocol::is_config_path(key)) {
    std::string t;
    Status e = protocol::get_value_text(c, key, &t);
    return fail(kUsage, e.message(), e.code());
  }
  if (g.json) {
    if (key.empty()) print_json({{"ok", true}, {"generation", gen}, {"config", parse(protocol::to_json(c, false))}});
    else print_json({{"ok", true}, {"generation", gen}, {"path", key}, {"value", json_at(c, key)}});
    return kOk;
  }
  if (!key.empty() && protocol::is_config_path(key)) {
    bool leaf = false;
    for (const auto& p : protocol::config_leaf_paths()) leaf = leaf || p == key;
    if (leaf) {
      std::string t;
      (void)protocol::get_value_text(c, key, &t);
      std::printf("%s\n", t.c_str());
      return kOk;
    }
  }
  bool any = false;
  for (const auto& p : protocol::config_leaf_paths()) {
    if (!key.empty() && p.compare(0, key.size() + 1, key + ".") != 0) continue;
    std::string t;
    (void)protocol::get_value_text(c, p, &t);
    std::printf("%s = %s\n", p.c_str(), t.c_str());
    any = true;
  }
  if (!any) {  // a field inside a whole value (calibration.left.fx)
    std::string t;
    (void)protocol::get_value_text(c, key, &t);
    std::printf("%s\n", t.c_str());
    return kOk;
  }
  std::printf("(generation %llu)\n", static_cast<unsigned long long>(gen));
  return kOk;
}

int apply(host::Device& dev, const protocol::ConfigUpdate& u) {
  protocol::DeviceConfig after;
  std::uint64_t gen = 0;
  std::vector<std::string> changed;
  Status s = dev.set_config(u, &after, &gen, &changed);
  if (!s.is_ok()) return fail_request(dev, s);
  if (g.json) {
    print_json({{"ok", true}, {"generation", gen}, {"changed", changed}});
  } else if (changed.empty()) {
    std::printf("no change (generation %llu)\n", static_cast<unsigned long long>(gen));
  } else {
    std::string list;
    for (const auto& p : changed) {
      std::string t;
      (void)protocol::get_value_text(after, p, &t);
      list += (list.empty() ? "" : ", ") + p + " = " + t;
    }
    std::printf("generation %llu: %s\n", static_cast<unsigned long long>(gen), list.c_str());
  }
  return kOk;
}

int cmd_set(const std::vector<std::string>& assignments, long long if_generation) {
  protocol::ConfigUpdate u;
  for (const auto& a : assignments) {
    Status s = protocol::parse_assignment(a, &u);
    if (!s.is_ok()) return fail(kUsage, s.message(), s.code());
  }
  if (if_generation >= 0) u.if_generation = static_cast<std::uint64_t>(if_generation);
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  return apply(*dev, u);
}

// "x,y,w,h": four numbers (their ranges are the device's to judge: it names the field).
bool parse_roi(const std::string& text, FocusRoi* out) {
  float v[4];
  std::size_t start = 0;
  for (int i = 0; i < 4; ++i) {
    const std::size_t comma = text.find(',', start);
    if ((i < 3) != (comma != std::string::npos)) return false;
    const std::string item = text.substr(start, i < 3 ? comma - start : std::string::npos);
    char* end = nullptr;
    v[i] = std::strtof(item.c_str(), &end);
    if (item.empty() || *end != '\0') return false;
    start = comma + 1;
  }
  *out = {v[0], v[1], v[2], v[3]};
  return true;
}

int cmd_focus_show() {
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  protocol::FocusStatus where;
  Params p;
  Status s = dev->get_focus(&where, &p);
  if (!s.is_ok()) return fail_request(*dev, s);
  protocol::DeviceConfig c;
  c.params = p;
  std::string mode;
  (void)protocol::get_value_text(c, "focus.mode", &mode);
  if (g.json) {
    json status = nullptr;
    if (where.known)
      status = {{"reason", to_string(where.reason)},     {"text", describe(where.reason)},
                {"distance_m", where.distance_m},        {"disparity_px", where.disparity_px},
                {"obstacle_distance_m", where.obstacle_distance_m}, {"ground_found", where.ground_found}};
    print_json({{"ok", true}, {"mode", mode}, {"settings", json_at(c, "focus")}, {"focus", status}});
    return kOk;
  }
  const auto& r = p.focus_roi;
  const auto& n = p.focus_nearest;
  if (p.focus_mode == FocusMode::kNearest) {
    std::printf("mode:      nearest (the nearest obstacle in the ROI, the road excluded)\n");
    std::printf("roi:       x %g, y %g, w %g, h %g (normalised)\n", r.x, r.y, r.w, r.h);
    std::printf("settings:  percentile %g, road below %g m or within %g px, hysteresis %g, max speed %g dpt/s\n",
                n.percentile, n.ground_height_m, n.ground_tolerance_px, n.hysteresis, n.max_speed_dioptres_per_s);
  } else if (p.focus_mode == FocusMode::kDisparity) {
    std::printf("mode:      disparity (%g px)\n", p.focus_disparity_px);
  } else {
    std::printf("mode:      distance (%g m)\n", p.focus_distance_m);
  }
  std::printf("focus:     %s\n", where.known ? where.describe().c_str() : "unknown (no frame processed yet)");
  return kOk;
}

int cmd_focus(const std::string& what, const std::string& roi_text, bool roi_given) {
  if (what == "show") {
    if (roi_given) return fail(kUsage, "--roi goes with focus nearest", StatusCode::kInvalidArgument);
    return cmd_focus_show();
  }
  protocol::ConfigUpdate u;
  if (what == "nearest") {
    std::optional<FocusRoi> roi;
    if (roi_given) {
      FocusRoi r;
      if (!parse_roi(roi_text, &r))
        return fail(kUsage, "--roi '" + roi_text + "' is not x,y,w,h (four numbers, e.g. 0.25,0.5,0.5,0.5)",
                    StatusCode::kInvalidArgument);
      roi = r;
    }
    u.focus_nearest(roi);
  } else {
    if (roi_given) return fail(kUsage, "--roi goes with focus nearest", StatusCode::kInvalidArgument);
    Status s = protocol::parse_assignment("focus.distance_m=" + what, &u);
    if (!s.is_ok()) return fail(kUsage, "METRES '" + what + "' is not a number (nor nearest or show)", s.code());
    s = protocol::parse_assignment("focus.mode=distance", &u);
    if (!s.is_ok()) return fail(kOther, s.message(), s.code());
  }
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  return apply(*dev, u);
}

int cmd_effect(const std::string& name, const std::string& state) {
  bool on;
  if (state == "on") on = true;
  else if (state == "off") on = false;
  else return fail(kUsage, "effect state '" + state + "' is not on or off", StatusCode::kInvalidArgument);
  protocol::ConfigUpdate u;
  u.effect(name, on);  // an unknown effect goes to the device, which names it
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  return apply(*dev, u);
}

int cmd_save() {
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  std::string path;
  Status s = dev->save(&path);
  if (!s.is_ok()) return fail_request(*dev, s);
  if (g.json) print_json({{"ok", true}, {"path", path}});
  else std::printf("saved to %s (on the device)\n", path.c_str());
  return kOk;
}

int cmd_reset() {
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  std::uint64_t gen = 0;
  Status s = dev->reset(&gen);
  if (!s.is_ok()) return fail_request(*dev, s);
  if (g.json) print_json({{"ok", true}, {"generation", gen}});
  else std::printf("configuration reset to the defaults (generation %llu; not saved)\n", static_cast<unsigned long long>(gen));
  return kOk;
}

// --- calibration ---------------------------------------------------------------
std::string fmt_num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

std::string describe_camera(const stereo::CameraIntrinsics& c) {
  std::string d;
  for (double v : c.distortion) d += (d.empty() ? "" : " ") + fmt_num(v);
  return "fx " + fmt_num(c.fx) + ", fy " + fmt_num(c.fy) + ", cx " + fmt_num(c.cx) + ", cy " + fmt_num(c.cy) +
         " px; distortion " + (d.empty() ? "none" : "[" + d + "]");
}

void print_calibration(const stereo::StereoCalibration& c) {
  std::printf("calibration:  %s\n", c.source.empty() ? "(no source recorded)" : c.source.c_str());
  std::printf("kind:         %s\n",
              c.rectified ? "rectified (the images are used as they come)"
                          : "unrectified (the device rectifies every frame)");
  std::printf("image size:   %dx%d px\n", c.width, c.height);
  std::printf("left:         %s\n", describe_camera(c.left).c_str());
  std::printf("right:        %s\n", describe_camera(c.right).c_str());
  const auto& r = c.rotation;
  std::printf("rotation:     [%s %s %s; %s %s %s; %s %s %s]\n", fmt_num(r[0]).c_str(), fmt_num(r[1]).c_str(),
              fmt_num(r[2]).c_str(), fmt_num(r[3]).c_str(), fmt_num(r[4]).c_str(), fmt_num(r[5]).c_str(),
              fmt_num(r[6]).c_str(), fmt_num(r[7]).c_str(), fmt_num(r[8]).c_str());
  const auto& t = c.translation_m;
  std::printf("translation:  [%s %s %s] m (baseline %s m)\n", fmt_num(t[0]).c_str(), fmt_num(t[1]).c_str(),
              fmt_num(t[2]).c_str(), fmt_num(c.baseline_m()).c_str());
  if (c.rectified && c.disparity_offset_px() != 0)
    std::printf("doffs:        %s px (cx right - cx left)\n", fmt_num(c.disparity_offset_px()).c_str());
}

json calibration_json(const std::optional<stereo::StereoCalibration>& c) {
  if (!c) return nullptr;
  protocol::DeviceConfig d;
  d.calibration = c;
  return parse(protocol::to_json(d, false))["calibration"];
}

int cmd_calibration_show() {
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  std::optional<stereo::StereoCalibration> c;
  std::uint64_t gen = 0;
  Status s = dev->get_calibration(&c, &gen);
  if (!s.is_ok()) return fail_request(*dev, s);
  if (g.json) {
    print_json({{"ok", true}, {"generation", gen}, {"installed", c.has_value()}, {"calibration", calibration_json(c)}});
    return kOk;
  }
  if (!c) {
    std::printf("calibration:  none installed (generation %llu)\n", static_cast<unsigned long long>(gen));
    return kOk;
  }
  print_calibration(*c);
  std::printf("(generation %llu)\n", static_cast<unsigned long long>(gen));
  return kOk;
}

// Installs (or, with no calibration, removes) on `dev` and saves unless told not
// to. The device keeps the calibration it replaces (previous_calibration) for
// `calibration rollback`.
int install_calibration_on(host::Device* dev, const std::optional<stereo::StereoCalibration>& c, bool save,
                           json result) {
  std::uint64_t gen = 0;
  Status s = c ? dev->set_calibration(*c, &gen) : dev->clear_calibration(&gen);
  if (!s.is_ok()) return fail_request(*dev, s);
  std::string path;
  if (save) {
    s = dev->save(&path);
    if (!s.is_ok())
      return fail_request(*dev, Status(s.code(), std::string(c ? "installed" : "cleared") + " (generation " +
                                                     std::to_string(gen) + ") but not saved: " + s.message()));
  }
  if (g.json) {
    result["ok"] = true;
    result["generation"] = gen;
    result["saved"] = save;
    if (save) result["path"] = path;
    print_json(result);
    return kOk;
  }
  if (c)
    std::printf("calibration %s installed: %dx%d, %s (generation %llu)\n", c->source.c_str(), c->width, c->height,
                c->rectified ? "rectified" : "unrectified: the device rectifies every frame",
                static_cast<unsigned long long>(gen));
  else
    std::printf("calibration cleared (generation %llu)\n", static_cast<unsigned long long>(gen));
  if (save) std::printf("saved to %s (on the device)\n", path.c_str());
  else std::printf("not saved (--no-save): `depthcue-ctl save` keeps it across restarts\n");
  return kOk;
}

int install_calibration(const std::optional<stereo::StereoCalibration>& c, bool save, json result) {
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  return install_calibration_on(dev.get(), c, save, std::move(result));
}

// Installs the calibration the last installation replaced (the device keeps it
// as previous_calibration; Device::rollback_calibration), and saves.
int cmd_calibration_rollback(bool no_save) {
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  std::optional<stereo::StereoCalibration> now;
  std::uint64_t gen = 0;
  Status s = dev->rollback_calibration(&now, &gen);
  if (s.code() == StatusCode::kFailedPrecondition) return fail(kOther, s.message(), s.code());
  if (!s.is_ok()) return fail_request(*dev, s);
  std::string path;
  if (!no_save) {
    s = dev->save(&path);
    if (!s.is_ok())
      return fail_request(*dev, Status(s.code(), "rolled back (generation " + std::to_string(gen) +
                                                     ") but not saved: " + s.message()));
  }
  if (g.json) {
    print_json({{"ok", true}, {"generation", gen}, {"saved", !no_save}, {"calibration", calibration_json(now)}});
    return kOk;
  }
  std::printf("rolled back to calibration %s (generation %llu); `calibration rollback` again undoes it\n",
              now ? now->source.c_str() : "(none)", static_cast<unsigned long long>(gen));
  if (!no_save) std::printf("saved to %s (on the device)\n", path.c_str());
  return kOk;
}

#if DEPTHCUE_CTL_WITH_CALIB
struct CalibrateArgs {
  int views = 20;
  std::string board = "9x6";
  double square_mm = 40.0;
  double max_edge_px = 3.0;
  double min_change = 0.1;
  int interval_ms = 250;
  int max_captures = 0;  // 0: 10 x views
  std::string out;
  bool no_install = false, no_save = false;
};

// The coverage grid as text: '#' a cell with corners, '.' one without.
std::string coverage_text(const std::vector<int>& cells, int cols, int rows) {
  std::string t;
  for (int y = 0; y < rows; ++y) {
    t += "    ";
    for (int x = 0; x < cols; ++x) t += cells[static_cast<std::size_t>(y) * cols + x] > 0 ? '#' : '.';
    t += '\n';
  }
  return t;
}

json coverage_json(const calib::Coverage& c) {
  return {{"cols", c.cols}, {"rows", c.rows}, {"left", c.left}, {"right", c.right},
          {"left_fraction", c.left_fraction}, {"right_fraction", c.right_fraction}};
}

// Captures views of a chessboard from the device's raw pair (snapshots),
// refusing blurred and repeated ones, calibrates (depthcue_calib, the same code
// as the set-up page's wizard), and installs the result.
int cmd_calibrate(const CalibrateArgs& a) {
  calib::BoardSpec board;
  {
    char x = 0;
    if (std::sscanf(a.board.c_str(), "%d%c%d", &board.inner_cols, &x, &board.inner_rows) != 3 || (x != 'x' && x != 'X'))
      return fail(kUsage, "--board '" + a.board + "' is not COLSxROWS (inner corners, e.g. 9x6)",
                  StatusCode::kInvalidArgument);
  }
  board.square_m = a.square_mm / 1000.0;
  calib::CalibratorOptions opt;
  opt.max_edge_width_px = a.max_edge_px;
  opt.min_pose_change = a.min_change;
  opt.min_views = a.views;
  Status s = calib::validate(board);
  if (s.is_ok()) s = calib::validate(opt);
  if (!s.is_ok()) {
    std::string m = s.message();
    // The options' names as the command line spells them.
    if (m.rfind("options.min_views", 0) == 0) m = "--views" + m.substr(17);
    else if (m.rfind("options.max_edge_width_px", 0) == 0) m = "--max-edge-px" + m.substr(25);
    else if (m.rfind("options.min_pose_change", 0) == 0) m = "--min-change" + m.substr(23);
    else if (m.rfind("board.square_m", 0) == 0) m = "--square-mm = " + fmt_num(a.square_mm) + " is out of range (0, 1000] mm";
    else if (m.rfind("board.", 0) == 0) m = "--board: " + m;
    return fail(kUsage, m, StatusCode::kInvalidArgument);
  }
  const int max_captures = a.max_captures > 0 ? a.max_captures : 10 * a.views;
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  std::unique_ptr<calib::StereoCalibrator> cal;
  std::map<std::string, int> refused;
  int captures = 0;
  ImageU8 pair;
  while ((!cal || cal->views() < a.views) && captures < max_captures) {
    if (captures > 0) std::this_thread::sleep_for(std::chrono::milliseconds(a.interval_ms));
    host::Frame f;
    s = dev->snapshot(protocol::StreamKind::kRawPair, protocol::Codec::kRaw, &f,
                      std::chrono::milliseconds(std::max(g.timeout_ms, 1000)));
    if (!s.is_ok()) return fail_request(*dev, Status(s.code(), "snapshot of the raw pair: " + s.message()));
    ++captures;
    s = f.to_rgb(&pair);
    if (!s.is_ok()) return fail(kOther, "the raw pair: " + s.message(), s.code());
    if (!cal) {
      cal = calib::StereoCalibrator::create(board, opt, pair.width() / 2, pair.height(), &s);
      if (!cal) return fail(kOther, "the raw pair (" + std::to_string(pair.width()) + "x" +
                                        std::to_string(pair.height()) + "): " + s.message(), s.code());
    }
    calib::ViewResult r;
    s = cal->add_side_by_side(pair.cview(), &r);
    if (!s.is_ok()) return fail(kOther, s.message(), s.code());
    if (r.verdict != calib::ViewVerdict::kAccepted) ++refused[calib::to_string(r.verdict)];
    if (!g.json) {
      const calib::Coverage c = cal->coverage();
      std::printf("capture %3d: %-60s views %d/%d, coverage %.0f %% / %.0f %%\n", captures, r.reason.c_str(),
                  cal->views(), a.views, 100 * c.left_fraction, 100 * c.right_fraction);
      std::fflush(stdout);
    }
  }
  if (!cal || cal->views() < a.views) {
    std::string why;
    for (const auto& [k, n] : refused) why += (why.empty() ? "" : ", ") + std::to_string(n) + " " + k;
    return fail(kOther,
                std::to_string(cal ? cal->views() : 0) + " of " + std::to_string(a.views) + " views accepted in " +
                    std::to_string(captures) + " captures (refused: " + (why.empty() ? "none" : why) +
                    "): show the board at more poses, or raise --max-captures",
                StatusCode::kFailedPrecondition);
  }
  calib::CalibrationResult res;
  s = cal->calibrate(&res);
  if (!s.is_ok()) return fail(kOther, s.message(), s.code());
  const calib::Coverage cov = cal->coverage();
  if (!a.out.empty()) {
    s = stereo::write_opencv_calibration(a.out, res.calibration);
    if (!s.is_ok()) return fail(kLocalFile, "--out: " + s.message(), s.code());
  }
  json result = {{"views", res.views},
                 {"captures", captures},
                 {"refused", refused},
                 {"rms_px", res.rms_px},
                 {"epipolar_rms_px", res.epipolar_rms_px},
                 {"epipolar_max_px", res.epipolar_max_px},
                 {"rectified_focal_length_px", res.rectified_focal_length_px},
                 {"baseline_m", res.calibration.baseline_m()},
                 {"coverage", coverage_json(cov)},
                 {"calibration", calibration_json(res.calibration)},
                 {"installed", !a.no_install}};
  if (!a.out.empty()) result["out"] = a.out;
  if (!g.json) {
    std::printf("calibrated: %s\n", calib::summary(res).c_str());
    std::printf("coverage, left (%.0f %%):\n%s", 100 * cov.left_fraction,
                coverage_text(cov.left, cov.cols, cov.rows).c_str());
    std::printf("coverage, right (%.0f %%):\n%s", 100 * cov.right_fraction,
                coverage_text(cov.right, cov.cols, cov.rows).c_str());
    if (!a.out.empty()) std::printf("written to %s\n", a.out.c_str());
  }
  if (a.no_install) {
    if (g.json) {
      result["ok"] = true;
      print_json(result);
    } else {
      std::printf("not installed (--no-install)\n");
    }
    return kOk;
  }
  return install_calibration_on(dev.get(), res.calibration, !a.no_save, std::move(result));
}
#endif

int cmd_calibration_load(const std::string& file, bool no_save) {
  stereo::StereoCalibration c;
  Status s = stereo::read_calibration_file(file, &c);
  if (!s.is_ok()) return fail(kLocalFile, s.message(), s.code());
  // The device keeps where it came from: a full path says more there than ours.
  if (char* full = ::realpath(file.c_str(), nullptr)) {
    c.source = full;
    std::free(full);
  }
  stereo::CalibrationFormat format = stereo::CalibrationFormat::kOpenCv;
  (void)stereo::detect_calibration_format(file, &format);
  return install_calibration(c, !no_save,
                             {{"file", file}, {"format", stereo::to_string(format)}, {"rectified", c.rectified},
                              {"calibration", calibration_json(c)}});
}

int cmd_calibration_clear(bool no_save) { return install_calibration(std::nullopt, !no_save, json::object()); }

void print_stats(const protocol::Statistics& st) {
  std::printf("uptime %.1f s | capture %.1f fps | processed %.1f fps | device latency %s ms | backend %s | "
              "disparity %s | camera %s | generation %llu\n",
              st.uptime_s, st.capture_fps, st.processed_fps, fmt_ms(st.device_latency_mean_ms).c_str(),
              st.backend.c_str(), protocol::to_string(st.disparity_source), st.camera_connected ? "connected" : "LOST",
              static_cast<unsigned long long>(st.config_generation));
  std::printf("frames: captured %llu, processed %llu, dropped before processing %llu, failed %llu, dropped for "
              "slow clients %llu; queued %llu bytes (max %llu)\n",
              static_cast<unsigned long long>(st.frames_captured), static_cast<unsigned long long>(st.frames_processed),
              static_cast<unsigned long long>(st.frames_dropped_before_processing),
              static_cast<unsigned long long>(st.frames_failed),
              static_cast<unsigned long long>(st.frames_dropped_subscribers),
              static_cast<unsigned long long>(st.frame_queue_bytes),
              static_cast<unsigned long long>(st.frame_queue_bytes_max));
  const auto& cap = st.capture;
  auto u = [](std::uint64_t v) { return static_cast<unsigned long long>(v); };
  std::printf("pipeline: enhanced %s, plain frames %llu (%llu past the deadline) | matcher %s, rectifying %s, bad-2.0 "
              "%s | GPU faults %llu, recoveries %llu | exposure to sent p50 %s ms, p99 %s ms\n",
              st.enhanced_ready ? "ready" : "NOT READY (plain pictures)", u(st.frames_plain),
              u(st.frames_deadline_missed),
              st.matcher.empty() ? "none" : st.matcher.c_str(), st.rectifying ? "yes" : "no",
              st.disparity_bad2_percent < 0 ? "unknown" : (fmt_ms(st.disparity_bad2_percent) + " %").c_str(),
              u(st.gpu_faults), u(st.gpu_recoveries), fmt_ms(st.exposure_to_sent_p50_ms).c_str(),
              fmt_ms(st.exposure_to_sent_p99_ms).c_str());
  if (st.focus.known) std::printf("focus: %s\n", st.focus.describe().c_str());
  std::printf("capture%s%s: camera lost %llu, back %llu", cap.source_kind.empty() ? "" : " ",
              cap.source_kind.c_str(), u(cap.camera_lost), u(cap.camera_returned));
  if (!cap.streams.empty())
    std::printf("; pairs %llu, unpaired left %llu, right %llu, out of order %llu, max skew %.0f us", u(cap.pairs),
                u(cap.unpaired_left), u(cap.unpaired_right), u(cap.out_of_order), cap.max_pair_skew_us);
  std::printf("\n");
  for (const auto& c : cap.streams)
    std::printf("  %s %s: frames received %llu, failed %llu, missing %llu, underrun %llu, rejected %llu, "
                "unpaired %llu; packets missing %llu, resent %llu, resend requests %llu\n",
                c.role.c_str(), c.name.c_str(), u(c.frames_received), u(c.frames_failed), u(c.frames_missing),
                u(c.frames_underrun), u(c.frames_rejected), u(c.frames_unpaired), u(c.packets_missing),
                u(c.packets_resent), u(c.resend_requests));
  std::printf("  %-18s %10s %10s %10s\n", "stage", "last ms", "mean ms", "max ms");
  for (const auto& s : st.stages)
    std::printf("  %-18s %10s %10s %10s\n", s.name.c_str(), fmt_ms(s.last_ms).c_str(), fmt_ms(s.mean_ms).c_str(),
                fmt_ms(s.max_ms).c_str());
  for (const auto& c : st.connections) {
    std::printf("  client %s \"%s\" SDK %s (%.0f s)\n", c.peer.c_str(), c.client_name.c_str(),
                c.sdk_version.empty() ? "unknown" : c.sdk_version.c_str(), c.connected_s);
    for (const auto& s : c.subscriptions)
      std::printf("    subscription %u %s/%s: sent %llu, dropped %llu, queued %u/%u\n", s.subscription_id,
                  protocol::to_string(s.stream), protocol::to_string(s.codec), static_cast<unsigned long long>(s.frames_sent),
                  static_cast<unsigned long long>(s.frames_dropped), s.queued_frames, s.queue_depth);
  }
}

int cmd_stats(bool watch, int interval_ms, int count) {
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  for (int i = 0; watch ? (count <= 0 || i < count) : i < 1; ++i) {
    if (i > 0) std::this_thread::sleep_for(std::chrono::milliseconds(interval_ms));
    protocol::Statistics st;
    Status s = dev->get_statistics(&st);
    if (!s.is_ok()) return fail_request(*dev, s);
    if (g.json) {
      print_json({{"ok", true}, {"statistics", parse(protocol::to_json(st))}});
    } else {
      if (watch) std::printf("---\n");
      print_stats(st);
    }
    std::fflush(stdout);
  }
  return kOk;
}

int cmd_snapshot(const std::string& file, const std::string& stream_name) {
  protocol::StreamKind stream;
  Status s = protocol::parse_stream_kind(stream_name, &stream);
  if (!s.is_ok()) return fail(kUsage, s.message(), s.code());
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  protocol::Codec codec;
  s = host::choose_frame_format(file, stream, dev->info().capabilities, &codec);
  if (!s.is_ok()) return fail(kUsage, s.message(), s.code());
  host::Frame f;
  s = dev->snapshot(stream, codec, &f, std::chrono::milliseconds(g.timeout_ms));
  if (!s.is_ok()) return fail_request(*dev, s);
  s = host::write_frame(f, file);
  if (!s.is_ok()) return fail(kLocalFile, s.message(), s.code());
  if (g.json) print_json({{"ok", true}, {"file", file}, {"frame", parse(protocol::to_json(f.meta))}});
  else
    std::printf("wrote %s: %s %dx%d %s, frame %llu, generation %llu%s\n", file.c_str(), protocol::to_string(stream),
                f.meta.width_px, f.meta.height_px, protocol::to_string(f.meta.codec),
                static_cast<unsigned long long>(f.meta.output_sequence),
                static_cast<unsigned long long>(f.meta.config_generation),
                f.meta.stale ? " (STALE: the camera is lost; this is the last good frame)" : "");
  return kOk;
}

/// The codec settings of `record` (0 = the device's defaults).
struct RecordCodec {
  int jpeg_quality = 0;
  int h264_bitrate_kbps = 0;
  int h264_vbv_buffer_kbit = 0;
  int h264_refresh_frames = 0;
};

int cmd_record(const std::string& dir, int frames, const std::string& stream_name, const std::string& codec_name,
               const RecordCodec& rc_codec) {
  protocol::StreamKind stream;
  Status s = protocol::parse_stream_kind(stream_name, &stream);
  if (!s.is_ok()) return fail(kUsage, s.message(), s.code());
  if (frames < 1 || frames > 1000000) return fail(kUsage, "--frames must be in [1, 1000000]", StatusCode::kInvalidArgument);
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 && ::mkdir(dir.c_str(), 0755) != 0)
    return fail(kLocalFile, dir + ": cannot create the folder: " + std::strerror(errno), StatusCode::kIoError);
  int rc = 0;
  auto dev = connect_or_fail(&rc);
  if (!dev) return rc;
  protocol::SubscribeOptions o;
  o.stream = stream;
  o.queue_depth = protocol::kMaxQueueDepth;
  if (stream == protocol::StreamKind::kDisparity) {
    o.codec = protocol::Codec::kRaw;
  } else if (codec_name.empty()) {
    o.codec = dev->info().capabilities.has_codec(protocol::Codec::kJpeg) ? protocol::Codec::kJpeg : protocol::Codec::kRaw;
  } else if (!(s = protocol::parse_codec(codec_name, &o.codec)).is_ok()) {
    return fail(kUsage, s.message(), s.code());
  }
  o.jpeg_quality = rc_codec.jpeg_quality;
  o.h264_bitrate_kbps = rc_codec.h264_bitrate_kbps;
  o.h264_vbv_buffer_kbit = rc_codec.h264_vbv_buffer_kbit;
  o.h264_refresh_frames = rc_codec.h264_refresh_frames;
  const bool h264 = o.codec == protocol::Codec::kH264;
  if (h264 && !dev->info().capabilities.has_codec(protocol::Codec::kH264))
    return fail(kUsage, "--codec h264: the device does not offer H.264 (a build without x264)", StatusCode::kUnavailable);
  const std::string ext = stream == protocol::StreamKind::kDisparity ? ".pfm" : (o.codec == protocol::Codec::kJpeg ? ".jpg" : ".ppm");
  // H.264: one Annex-B file of every access unit in order (the device starts the
  // subscription on a keyframe with its SPS and PPS, so the file plays from its
  // first byte), written as stream.h264.part and renamed when complete.
  const std::string h264_path = dir + "/stream.h264";
  FILE* h264_file = nullptr;
  if (h264 && (h264_file = std::fopen((h264_path + ".part").c_str(), "wb")) == nullptr)
    return fail(kLocalFile, h264_path + ".part: cannot create: " + std::strerror(errno), StatusCode::kIoError);
  struct Closer {
    FILE*& f;
    ~Closer() {
      if (f != nullptr) std::fclose(f);
    }
  } closer{h264_file};
  std::uint64_t h264_bytes = 0;
  auto sub = dev->subscribe(o, &s, 64);
  if (!sub) return fail_request(*dev, s);
  std::string index;
  host::Frame f;
  int got = 0;
  std::uint64_t first_seq = 0, last_seq = 0;
  while (got < frames) {
    if (!sub->next(&f, std::chrono::milliseconds(g.timeout_ms)))
      return fail(kUnreachable, "no frame for " + std::to_string(g.timeout_ms) + " ms after " + std::to_string(got) +
                                    " frames (" + dev->last_error() + ")",
                  StatusCode::kTimeout);
    json line = parse(protocol::to_json(f.meta));
    if (h264) {
      if (std::fwrite(f.payload.data(), 1, f.payload.size(), h264_file) != f.payload.size())
        return fail(kLocalFile, h264_path + ".part: write failed: " + std::strerror(errno), StatusCode::kIoError);
      line["file"] = "stream.h264";
      line["offset"] = h264_bytes;
      line["bytes"] = f.payload.size();
      h264_bytes += f.payload.size();
    } else {
      char name[64];
      std::snprintf(name, sizeof name, "frame_%06d%s", got, ext.c_str());
      s = host::write_frame(f, dir + "/" + name);
      if (!s.is_ok()) return fail(kLocalFile, s.message(), s.code());
      line["file"] = name;
    }
    line["receive_time_unix_ns"] = f.receive_time_unix_ns;
    index += line.dump() + "\n";
    if (got == 0) first_seq = f.meta.output_sequence;
    last_seq = f.meta.output_sequence;
    ++got;
  }
  if (h264) {
    const bool ok = std::fflush(h264_file) == 0 && ::fsync(fileno(h264_file)) == 0;
    std::fclose(h264_file);
    h264_file = nullptr;
    if (!ok || std::rename((h264_path + ".part").c_str(), h264_path.c_str()) != 0)
      return fail(kLocalFile, h264_path + ": cannot complete: " + std::strerror(errno), StatusCode::kIoError);
  }
  s = io::write_file_atomically(dir + "/frames.jsonl", index.data(), index.size());
  if (!s.is_ok()) return fail(kLocalFile, s.message(), s.code());
  const std::uint64_t lost = (last_seq - first_seq + 1) - static_cast<std::uint64_t>(got);
  if (g.json)
    print_json({{"ok", true}, {"dir", dir}, {"frames", got}, {"lost", lost}, {"dropped_on_host", sub->dropped_on_host()}});
  else if (h264)
    std::printf("recorded %d frames into %s (H.264, %llu bytes; frames.jsonl has their headers and offsets; %llu "
                "lost on the way)\n",
                got, h264_path.c_str(), static_cast<unsigned long long>(h264_bytes),
                static_cast<unsigned long long>(lost));
  else
    std::printf("recorded %d frames into %s (frames.jsonl has their headers; %llu lost on the way)\n", got, dir.c_str(),
                static_cast<unsigned long long>(lost));
  return kOk;
}

// Subscribes to a stream and prints every event as it comes: the device's and the
// SDK's picture watch (frozen, late, stalled), then a summary of the frames.
int cmd_watch(const std::string& stream_name, double duration_s, const host::PictureWatchOptions& limits,
              float rate_fps) {
  protocol::StreamKind stream;
  Status s = protocol::parse_stream_kind(stream_name, &stream);
  if (!s.is_ok()) return fail(kUsage, s.message(), s.code());
  if (!(s = host::validate(limits)).is_ok()) return fail(kUsage, s.message(), s.code());
  if (duration_s < 0 || duration_s > 86400)
    return fail(kUsage, "--duration-s must be in [0, 86400] (0 = until interrupted)", StatusCode::kInvalidArgument);
  // Declared before the Device: its callbacks use them until it is gone.
  const auto t0 = std::chrono::steady_clock::now();
  std::mutex mu;
  std::map<std::string, int> counts;
  host::ConnectOptions o;
  o.client_name = "depthcue-ctl watch";
  o.reconnect = true;  // a lost connection is what a watch is there to see: stalled, then back
  o.connect_timeout = std::chrono::milliseconds(std::min(g.timeout_ms, 5000));
  o.request_timeout = std::chrono::milliseconds(g.timeout_ms);
  o.picture_watch = limits;
  int rc = 0;
  if (!take_credentials(&o, &rc)) return rc;
  auto dev = host::Device::connect(g.device, o, &s);
  if (!dev) return fail_connect(s);
  dev->set_event_callback([&](const protocol::Event& e) {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::lock_guard<std::mutex> lock(mu);
    const bool watch_kind = e.kind == protocol::Event::Kind::kFrozen || e.kind == protocol::Event::Kind::kLate ||
                            e.kind == protocol::Event::Kind::kStalled;
    counts[std::string(protocol::to_string(e.kind)) + (watch_kind && !e.raised ? "_cleared" : "")]++;
    if (g.json) {
      json j = {{"event", protocol::to_string(e.kind)}, {"t_s", t}, {"time_unix_ns", e.time_unix_ns},
                {"description", e.describe()}, {"text", e.text}};
      if (watch_kind) {
        j["raised"] = e.raised;
        j["subscription_id"] = e.subscription_id;
        j["stream"] = protocol::to_string(e.stream);
        j["duration_ms"] = e.duration_ms;
      }
      print_json(j);
    } else {
      std::printf("%8.3f s  %s\n", t, e.describe().c_str());
    }
    std::fflush(stdout);
  });
  protocol::SubscribeOptions so;
  so.stream = stream;
  so.codec = stream != protocol::StreamKind::kDisparity && dev->info().capabilities.has_codec(protocol::Codec::kJpeg)
                 ? protocol::Codec::kJpeg
                 : protocol::Codec::kRaw;
  so.max_rate_fps = rate_fps;
  auto sub = dev->subscribe(so, &s, 8);
  if (!sub) return fail_request(*dev, s);
  if (!g.json) {
    std::printf("watching %s (%s) of %s: frozen after %d frames / %lld ms, late above %lld ms, stalled after %lld ms "
                "(0 = off), device clock %s%s\n",
                protocol::to_string(stream), protocol::to_string(so.codec), g.device.c_str(), limits.frozen_frames,
                static_cast<long long>(limits.frozen_after.count()), static_cast<long long>(limits.late_after.count()),
                static_cast<long long>(limits.stalled_after.count()), host::to_string(limits.clock),
                duration_s > 0 ? "" : "; until interrupted");
    std::fflush(stdout);
  }
  std::uint64_t frames = 0, plain = 0, stale = 0, deadline = 0;
  double max_age_ms = 0;
  host::Frame f;
  const auto end = t0 + std::chrono::duration<double>(duration_s);
  while (duration_s <= 0 || std::chrono::steady_clock::now() < end) {
    if (!sub->next(&f, std::chrono::milliseconds(200))) {
      if (sub->ended()) break;
      continue;
    }
    ++frames;
    plain += f.meta.plain;
    stale += f.meta.stale;
    deadline += f.meta.plain_reason == protocol::PlainReason::kDeadline;
    if (!f.meta.stale) max_age_ms = std::max(max_age_ms, f.age_ms());
  }
  const std::uint64_t dropped = sub->dropped_on_host();
  sub.reset();
  std::lock_guard<std::mutex> lock(mu);
  if (g.json) {
    print_json({{"ok", true}, {"frames", frames}, {"plain", plain}, {"plain_deadline", deadline}, {"stale", stale},
                {"max_age_ms", max_age_ms}, {"dropped_on_host", dropped}, {"events", counts}});
  } else {
    std::printf("%llu frames (%llu plain, %llu of them past the device's deadline; %llu stale), oldest %.1f ms on "
                "arrival; events:",
                static_cast<unsigned long long>(frames), static_cast<unsigned long long>(plain),
                static_cast<unsigned long long>(deadline), static_cast<unsigned long long>(stale), max_age_ms);
    if (counts.empty()) std::printf(" none");
    for (const auto& [k, n] : counts) std::printf(" %s %d", k.c_str(), n);
    std::printf("\n");
  }
  return kOk;
}

// --- credentials ------------------------------------------------------------------
// The device's store by default: depthcued's default config folder's credentials file.
std::string default_store() {
  if (const char* x = std::getenv("XDG_STATE_HOME"); x && *x) return std::string(x) + "/depthcue/credentials";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.local/state/depthcue/credentials";
  return "/var/lib/depthcue/credentials";
}

const char* kStoreComment =
    "depthcue credentials store: the credentials depthcued accepts, one per line: KEY_ID ROLE SECRET.\n"
    "Keep it secret (mode 0600). Change it with depthcue-ctl credentials create|rotate|revoke.";

std::string client_comment(const protocol::Credential& c) {
  return "depthcue credential " + c.key_id + " (role " + protocol::to_string(c.role) +
         "). Keep it secret (mode 0600).\nUse: depthcue-ctl --credentials FILE ... or DEPTHCUE_CREDENTIALS=FILE";
}

// The store's credentials; a missing store is empty when `may_be_missing`.
int read_store(const std::string& store, bool may_be_missing, std::vector<protocol::Credential>* list) {
  Status s = protocol::read_credentials_file(store, list);
  if (s.code() == StatusCode::kNotFound && may_be_missing) {
    list->clear();
    return kOk;
  }
  if (!s.is_ok()) return fail(kLocalFile, "--store: " + s.message(), s.code());
  return kOk;
}

int write_files(const protocol::Credential& c, const std::string& out, const std::string& store,
                const std::vector<protocol::Credential>& list) {
  // The client's file first: a store that names a secret nobody holds is harmless.
  Status s = protocol::write_credentials_file(out, {c}, client_comment(c));
  if (!s.is_ok()) return fail(kLocalFile, "--out: " + s.message(), s.code());
  s = protocol::write_credentials_file(store, list, kStoreComment);
  if (!s.is_ok()) return fail(kLocalFile, "--store: " + s.message(), s.code());
  return kOk;
}

int cmd_credentials_create(const std::string& role_text, const std::string& key_id, const std::string& out,
                           const std::string& store, bool force) {
  protocol::Role role;
  if (!protocol::parse_role(role_text, &role).is_ok() || role == protocol::Role::kNone)
    return fail(kUsage, "--role '" + role_text + "' is not viewer or installer", StatusCode::kInvalidArgument);
  struct stat st {};
  if (!force && ::lstat(out.c_str(), &st) == 0)
    return fail(kLocalFile, "--out: " + out + " exists (--force replaces it)", StatusCode::kFailedPrecondition);
  std::vector<protocol::Credential> list;
  if (int rc = read_store(store, true, &list); rc != kOk) return rc;
  protocol::Credential c;
  Status s = protocol::make_credential(role, key_id, &c);
  if (!s.is_ok()) return fail(kUsage, "--key-id: " + s.message(), s.code());
  for (const auto& e : list)
    if (e.key_id == c.key_id)
      return fail(kUsage, "key " + c.key_id + " is in " + store + " already (credentials rotate --key-id " + c.key_id +
                              " gives it a new secret)",
                  StatusCode::kInvalidArgument);
  list.push_back(c);
  if (int rc = write_files(c, out, store, list); rc != kOk) return rc;
  if (g.json)
    print_json({{"ok", true}, {"key_id", c.key_id}, {"role", protocol::to_string(role)}, {"out", out}, {"store", store},
                {"credentials", list.size()}});
  else
    std::printf("created %s (role %s): the client's file is %s (mode 0600); %s holds %zu credential%s\n",
                c.key_id.c_str(), protocol::to_string(role), out.c_str(), store.c_str(), list.size(),
                list.size() == 1 ? "" : "s");
  return kOk;
}

int cmd_credentials_rotate(const std::string& key_id, const std::string& out, const std::string& store) {
  std::vector<protocol::Credential> list;
  if (int rc = read_store(store, false, &list); rc != kOk) return rc;
  auto it = std::find_if(list.begin(), list.end(), [&](const auto& e) { return e.key_id == key_id; });
  if (it == list.end())
    return fail(kUsage, "key " + key_id + " is not in " + store + " (credentials list names them)",
                StatusCode::kNotFound);
  protocol::Credential c;
  Status s = protocol::make_credential(it->role, key_id, &c);
  if (!s.is_ok()) return fail(kOther, s.message(), s.code());
  *it = c;
  if (int rc = write_files(c, out, store, list); rc != kOk) return rc;
  if (g.json)
    print_json({{"ok", true}, {"key_id", key_id}, {"role", protocol::to_string(c.role)}, {"out", out}, {"store", store}});
  else
    std::printf("rotated %s (role %s): the new secret is in %s; the old one is refused from the next connection on\n",
                key_id.c_str(), protocol::to_string(c.role), out.c_str());
  return kOk;
}

int cmd_credentials_revoke(const std::string& key_id, const std::string& store) {
  std::vector<protocol::Credential> list;
  if (int rc = read_store(store, false, &list); rc != kOk) return rc;
  const auto before = list.size();
  list.erase(std::remove_if(list.begin(), list.end(), [&](const auto& e) { return e.key_id == key_id; }), list.end());
  if (list.size() == before)
    return fail(kUsage, "key " + key_id + " is not in " + store + " (credentials list names them)",
                StatusCode::kNotFound);
  Status s = protocol::write_credentials_file(store, list, kStoreComment);
  if (!s.is_ok()) return fail(kLocalFile, "--store: " + s.message(), s.code());
  if (g.json) print_json({{"ok", true}, {"key_id", key_id}, {"store", store}, {"credentials", list.size()}});
  else std::printf("revoked %s: refused from the next connection on; %s holds %zu\n", key_id.c_str(), store.c_str(),
                   list.size());
  return kOk;
}

int cmd_credentials_list(const std::string& store) {
  std::vector<protocol::Credential> list;
  if (int rc = read_store(store, false, &list); rc != kOk) return rc;
  if (g.json) {
    json a = json::array();
    for (const auto& c : list) a.push_back({{"key_id", c.key_id}, {"role", protocol::to_string(c.role)}});
    print_json({{"ok", true}, {"store", store}, {"credentials", a}});
    return kOk;
  }
  std::printf("%s: %zu credential%s (secrets not shown)\n", store.c_str(), list.size(), list.size() == 1 ? "" : "s");
  for (const auto& c : list) std::printf("  %s  %s\n", c.key_id.c_str(), protocol::to_string(c.role));
  return kOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"depthcue-ctl " + std::string(protocol::kSoftwareVersion) + ": configure and inspect a depthcue camera"};
  app.set_version_flag("--version", std::string("depthcue-ctl ") + DEPTHCUE_VERSION_STRING, "print the version and exit");
  app.require_subcommand(1);
  app.fallthrough();  // global options (--json, --device) also after the command
  const char* env = std::getenv("DEPTHCUE_DEVICE");
  g.device = env && *env ? env : "tcp://127.0.0.1:7530";
  app.add_option("--device", g.device,
                 "the camera: tcp://HOST:PORT, usb://VID:PID (the first attached, e.g. usb://1209:0001) or "
                 "usb://serial/SERIAL (default: $DEPTHCUE_DEVICE or tcp://127.0.0.1:7530)")
      ->capture_default_str();
  const char* cred_env = std::getenv("DEPTHCUE_CREDENTIALS");
  g.credentials = cred_env && *cred_env ? cred_env : "";
  app.add_option("--credentials", g.credentials,
                 "authenticate with this credentials file (from `credentials create`; mode 0600) "
                 "[default: $DEPTHCUE_CREDENTIALS, else none]");
  app.add_flag("--json", g.json, "print the result (or the error) as one JSON object");
  app.add_option("--timeout-ms", g.timeout_ms, "request and frame timeout")->capture_default_str()->check(CLI::Range(100, 600000));

  int discover_timeout = 1000, discover_port = protocol::kDefaultDiscoveryPort;
  std::vector<std::string> discover_addresses;
  bool discover_usb_only = false;
  auto* discover = app.add_subcommand("discover", "find cameras by UDP broadcast (or at --address) and attached over USB");
  discover->add_flag("--usb", discover_usb_only, "only the cameras attached over USB (no network probe)");
  discover->add_option("--wait-ms", discover_timeout, "how long to collect replies")->capture_default_str()->check(CLI::Range(10, 60000));
  discover->add_option("--address", discover_addresses, "probe HOST[:PORT] instead of broadcasting (repeatable)");
  discover->add_option("--port", discover_port, "discovery port")->capture_default_str()->check(CLI::Range(1, 65535));

  auto* info = app.add_subcommand("info", "the device's identity, source, capabilities");
  std::string get_key;
  auto* get = app.add_subcommand("get", "the configuration, or one value or group (dotted path, e.g. focus.distance_m)");
  get->add_option("KEY", get_key, "dotted path");
  std::vector<std::string> assignments;
  long long if_generation = -1;
  auto* set = app.add_subcommand("set", "change configuration values: set KEY=VALUE ... (one validated update)");
  set->add_option("KEY=VALUE", assignments, "e.g. focus.distance_m=3 dof.aperture_mm=8 contrast.gamma=1.6,1.8")->required();
  set->add_option("--if-generation", if_generation, "apply only if the configuration is still at this generation");
  std::string focus_what, focus_roi;
  auto* focus = app.add_subcommand(
      "focus", "focus METRES (at a distance) | focus nearest [--roi x,y,w,h] (on the nearest obstacle) | focus show");
  focus->add_option("WHAT", focus_what,
                    "a distance in metres (0, 10000]; nearest: follow the nearest obstacle in the ROI; show: the "
                    "focus mode, and where the device focuses and why")
      ->required();
  auto* focus_roi_opt = focus->add_option(
      "--roi", focus_roi, "with nearest: the region of interest x,y,w,h normalised to the picture (default: the "
                          "device's; factory 0.25,0.5,0.5,0.5, the lower middle)");
  std::string effect_name, effect_state;
  auto* effect = app.add_subcommand("effect", "switch an effect: effect dof|contrast|usm|desat on|off");
  effect->add_option("EFFECT", effect_name, "dof, contrast, usm or desat")->required();
  effect->add_option("STATE", effect_state, "on or off")->required();
  auto* save = app.add_subcommand("save", "save the running configuration on the device");
  auto* reset = app.add_subcommand("reset", "reset the running configuration to the defaults (not saved)");
  bool watch = false;
  int interval_ms = 1000, count = 0;
  auto* stats = app.add_subcommand("stats", "frame rates, per-stage latency, drops, clients");
  stats->add_flag("--watch", watch, "repeat every --interval-ms");
  stats->add_option("--interval-ms", interval_ms, "watch interval")->capture_default_str()->check(CLI::Range(100, 600000));
  stats->add_option("--count", count, "with --watch: stop after this many (0 = until interrupted)")->capture_default_str();
  std::string snap_file, snap_stream = "enhanced";
  auto* snapshot = app.add_subcommand("snapshot", "save the next frame: snapshot FILE (.jpg, .ppm, .png, .pfm)");
  snapshot->add_option("FILE", snap_file, "output file; its extension picks the format")->required();
  snapshot->add_option("--stream", snap_stream, "enhanced, disparity or raw")->capture_default_str();
  auto* calibration = app.add_subcommand(
      "calibration", "the stereo calibration on the device: calibration show | load FILE [--no-save] | clear [--no-save] | "
      "rollback [--no-save]");
  calibration->require_subcommand(1);
  calibration->fallthrough();
  auto* cal_show = calibration->add_subcommand("show", "print the installed calibration (\"none installed\" if none)");
  std::string cal_file;
  bool cal_load_no_save = false, cal_clear_no_save = false;
  auto* cal_load = calibration->add_subcommand(
      "load", "read FILE here (OpenCV YAML/XML, KITTI calib_cam_to_cam.txt, Middlebury calib.txt), install it on "
              "the device and save the configuration there");
  cal_load->add_option("FILE", cal_file, "the calibration file")->required();
  cal_load->add_flag("--no-save", cal_load_no_save, "install it without saving (lost at the device's restart)");
  auto* cal_clear = calibration->add_subcommand("clear", "remove the installed calibration and save the configuration");
  cal_clear->add_flag("--no-save", cal_clear_no_save, "remove it without saving");
  bool cal_rollback_no_save = false;
  auto* cal_rollback = calibration->add_subcommand(
      "rollback", "install again the calibration that the last installation replaced (the device keeps it) and save");
  cal_rollback->add_flag("--no-save", cal_rollback_no_save, "roll back without saving");
#if DEPTHCUE_CTL_WITH_CALIB
  CalibrateArgs cal_args;
  auto* calibrate = app.add_subcommand(
      "calibrate", "calibrate the stereo pair from views of a chessboard held in front of it (the device's raw "
                   "pair), refusing blurred and repeated views, and install the result (docs/FIELD.md)");
  calibrate->add_option("--views", cal_args.views, "views to collect, [3, 1000]")->capture_default_str();
  calibrate->add_option("--board", cal_args.board, "the board's inner corners, COLSxROWS")->capture_default_str();
  calibrate->add_option("--square-mm", cal_args.square_mm, "the board's square side, mm")->capture_default_str();
  calibrate->add_option("--max-edge-px", cal_args.max_edge_px,
                        "refuse a view whose board edges are wider than this (blurred), px")
      ->capture_default_str();
  calibrate->add_option("--min-change", cal_args.min_change,
                        "refuse a view whose board moved by less than this fraction of its size (a repeat)")
      ->capture_default_str();
  calibrate->add_option("--interval-ms", cal_args.interval_ms, "between captures, ms")
      ->capture_default_str()
      ->check(CLI::Range(0, 60000));
  calibrate->add_option("--max-captures", cal_args.max_captures, "give up after this many captures (0: 10 x --views)")
      ->capture_default_str()
      ->check(CLI::Range(0, 100000));
  calibrate->add_option("--out", cal_args.out, "also write the calibration to this OpenCV YAML/XML file");
  calibrate->add_flag("--no-install", cal_args.no_install, "do not install it on the device");
  calibrate->add_flag("--no-save", cal_args.no_save, "install it without saving");
#endif
  std::string rec_dir, rec_stream = "enhanced", rec_codec;
  int rec_frames = 0;
  auto* record = app.add_subcommand("record", "save N consecutive frames: record DIR --frames N");
  record->add_option("DIR", rec_dir, "output folder (created if missing)")->required();
  record->add_option("--frames", rec_frames, "how many frames")->required();
  record->add_option("--stream", rec_stream, "enhanced, disparity or raw")->capture_default_str();
  record->add_option("--codec", rec_codec,
                     "raw, jpeg (frame_NNNNNN.jpg) or h264 (one Annex-B file, stream.h264); default: jpeg where the "
                     "device has it");
  RecordCodec rec_settings;
  record->add_option("--jpeg-quality", rec_settings.jpeg_quality, "jpeg: [1, 100]; 0 = the device's default (85)");
  record->add_option("--h264-bitrate-kbps", rec_settings.h264_bitrate_kbps,
                     "h264: the bitrate cap, kbit/s, [100, 100000]; 0 = the device's default (20000)");
  record->add_option("--h264-vbv-kbit", rec_settings.h264_vbv_buffer_kbit,
                     "h264: the VBV buffer, kbit, [10, 100000]; 0 = bitrate / 15");
  record->add_option("--h264-refresh-frames", rec_settings.h264_refresh_frames,
                     "h264: the intra-refresh period, frames, [2, 300]; 0 = 7");

  auto* credentials = app.add_subcommand(
      "credentials", "provision credentials (on the device, or with its store at hand): credentials create --role "
                     "viewer|installer --out FILE | rotate --key-id ID --out FILE | revoke --key-id ID | list");
  credentials->require_subcommand(1);
  credentials->fallthrough();
  std::string cred_role, cred_key_id, cred_out, cred_store = default_store();
  bool cred_force = false;
  auto add_store = [&](CLI::App* c) {
    c->add_option("--store", cred_store, "the device's credentials file (depthcued --credentials-file)")
        ->capture_default_str();
  };
  auto* cred_create = credentials->add_subcommand(
      "create", "a new credential: its file for the client (--out) and its entry in the device's store");
  cred_create->add_option("--role", cred_role, "viewer or installer")->required();
  cred_create->add_option("--out", cred_out, "the client's credentials file to write (mode 0600)")->required();
  cred_create->add_option("--key-id", cred_key_id, "its id (default: ROLE-8 random hex digits)");
  cred_create->add_flag("--force", cred_force, "replace an existing --out file");
  add_store(cred_create);
  auto* cred_rotate = credentials->add_subcommand(
      "rotate", "a new secret for a key (same id and role): the old one is refused from the next connection on");
  cred_rotate->add_option("--key-id", cred_key_id, "the key")->required();
  cred_rotate->add_option("--out", cred_out, "the client's new credentials file (mode 0600)")->required();
  add_store(cred_rotate);
  auto* cred_revoke = credentials->add_subcommand("revoke", "remove a key from the device's store");
  cred_revoke->add_option("--key-id", cred_key_id, "the key")->required();
  add_store(cred_revoke);
  auto* cred_list = credentials->add_subcommand("list", "the keys of the device's store and their roles");
  add_store(cred_list);

  std::string watch_stream = "enhanced";
  double watch_duration_s = 10;
  float watch_rate = 0;
  host::PictureWatchOptions watch_limits;
  int watch_frozen_ms = static_cast<int>(watch_limits.frozen_after.count());
  int watch_late_ms = static_cast<int>(watch_limits.late_after.count());
  int watch_stalled_ms = static_cast<int>(watch_limits.stalled_after.count());
  bool watch_synchronised = false;
  auto* watch_cmd = app.add_subcommand(
      "watch", "subscribe and print every event as it comes: the device's, and frozen, late and stalled pictures");
  watch_cmd->add_option("--stream", watch_stream, "enhanced, disparity or raw")->capture_default_str();
  watch_cmd->add_option("--duration-s", watch_duration_s, "how long, s (0 = until interrupted)")->capture_default_str();
  watch_cmd->add_option("--rate-fps", watch_rate, "at most this many frames a second (0 = every frame)")
      ->capture_default_str();
  watch_cmd->add_option("--frozen-frames", watch_limits.frozen_frames, "frozen: this many frames of one picture (0 = off)")
      ->capture_default_str();
  watch_cmd->add_option("--frozen-ms", watch_frozen_ms, "frozen: ... spanning at least this long")->capture_default_str();
  watch_cmd->add_option("--late-ms", watch_late_ms, "late: a frame older than this on arrival (0 = off)")
      ->capture_default_str();
  watch_cmd->add_option("--stalled-ms", watch_stalled_ms, "stalled: no frame for this long (0 = off)")
      ->capture_default_str();
  watch_cmd->add_flag("--synchronised-clocks", watch_synchronised,
                      "the device's and this host's clocks are synchronised (PTP, NTP): take its exposure times as "
                      "they are (default: estimate the offset)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    g.command = app.get_subcommands().empty() ? "usage" : app.get_subcommands().front()->get_name();
    std::string what = e.what();
    if (g.command == "usage" && !g.json) return app.exit(e);  // CLI11's message and usage
    return fail(kUsage, what + " (see --help)", StatusCode::kInvalidArgument);
  }
  g.command = app.get_subcommands().front()->get_name();
  if (*discover) return cmd_discover(discover_timeout, discover_addresses, discover_port, discover_usb_only);
  if (*info) return cmd_info();
  if (*get) return cmd_get(get_key);
  if (*set) return cmd_set(assignments, if_generation);
  if (*focus) return cmd_focus(focus_what, focus_roi, focus_roi_opt->count() > 0);
  if (*effect) return cmd_effect(effect_name, effect_state);
  if (*save) return cmd_save();
  if (*reset) return cmd_reset();
  if (*stats) return cmd_stats(watch, interval_ms, count);
  if (*snapshot) return cmd_snapshot(snap_file, snap_stream);
  if (*record) return cmd_record(rec_dir, rec_frames, rec_stream, rec_codec, rec_settings);
  if (*watch_cmd) {
    watch_limits.frozen_after = std::chrono::milliseconds(watch_frozen_ms);
    watch_limits.late_after = std::chrono::milliseconds(watch_late_ms);
    watch_limits.stalled_after = std::chrono::milliseconds(watch_stalled_ms);
    watch_limits.clock = watch_synchronised ? host::DeviceClock::kSynchronised : host::DeviceClock::kEstimated;
    return cmd_watch(watch_stream, watch_duration_s, watch_limits, watch_rate);
  }
  if (*credentials) {
    g.command = "credentials " + credentials->get_subcommands().front()->get_name();
    if (*cred_create) return cmd_credentials_create(cred_role, cred_key_id, cred_out, cred_store, cred_force);
    if (*cred_rotate) return cmd_credentials_rotate(cred_key_id, cred_out, cred_store);
    if (*cred_revoke) return cmd_credentials_revoke(cred_key_id, cred_store);
    if (*cred_list) return cmd_credentials_list(cred_store);
  }
  if (*calibration) {
    g.command = "calibration " + calibration->get_subcommands().front()->get_name();
    if (*cal_show) return cmd_calibration_show();
    if (*cal_load) return cmd_calibration_load(cal_file, cal_load_no_save);
    if (*cal_clear) return cmd_calibration_clear(cal_clear_no_save);
    if (*cal_rollback) return cmd_calibration_rollback(cal_rollback_no_save);
  }
#if DEPTHCUE_CTL_WITH_CALIB
  if (*calibrate) {
    g.command = "calibrate";
    return cmd_calibrate(cal_args);
  }
#endif
  return fail(kUsage, "no command", StatusCode::kInvalidArgument);
}
