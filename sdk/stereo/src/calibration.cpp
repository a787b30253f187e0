// Stereo calibration: validation and the OpenCV-free readers (Middlebury, KITTI).
#include "depthcue/stereo/calibration.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <sstream>

#include "depthcue/io/file.h"

namespace depthcue::stereo {
namespace {

Status bad(const std::string& name, const std::string& what) { return {StatusCode::kBadFormat, name + ": " + what}; }

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// Numbers separated by blanks, ';', ',' or brackets; false on anything else.
bool parse_numbers(const std::string& text, std::vector<double>* out) {
  out->clear();
  std::string t = text;
  for (char& ch : t)
    if (ch == '[' || ch == ']' || ch == ';' || ch == ',') ch = ' ';
  const char* p = t.c_str();
  while (true) {
    while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') ++p;
    if (*p == '\0') return true;
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(p, &end);
    if (end == p || errno == ERANGE || !std::isfinite(v)) return false;
    out->push_back(v);
    p = end;
  }
}

Status read_text(const std::string& path, std::string* text) {
  std::vector<std::uint8_t> bytes;
  if (Status s = io::read_file(path, &bytes, 1 << 20); !s) return s;
  text->assign(bytes.begin(), bytes.end());
  return Status::ok();
}

// `v` as an int where it is one: a double beyond int's range (a width of 1e10)
// has no int value, and casting it would be undefined.
bool to_int(double v, int* out) {
  if (!(v >= std::numeric_limits<int>::min() && v <= std::numeric_limits<int>::max()) || v != std::trunc(v))
    return false;
  *out = static_cast<int>(v);
  return true;
}

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

double StereoCalibration::baseline_m() const {
  return std::sqrt(translation_m[0] * translation_m[0] + translation_m[1] * translation_m[1] +
                   translation_m[2] * translation_m[2]);
}

CameraModel StereoCalibration::camera_model() const {
  CameraModel m;
  m.focal_length_px = static_cast<float>(focal_length_px());
  m.baseline_m = static_cast<float>(baseline_m());
  m.calibrated = true;
  return m;
}

Status validate(const StereoCalibration& c) {
  const std::string src = c.source.empty() ? "calibration" : c.source;
  auto err = [&](const std::string& m) -> Status { return {StatusCode::kInvalidArgument, src + ": " + m}; };
  if (c.width <= 0 || c.height <= 0 || c.width > 32768 || c.height > 32768)
    return err("image size " + std::to_string(c.width) + "x" + std::to_string(c.height) + " is out of range [1, 32768]");
  for (const auto* cam : {&c.left, &c.right}) {
    const char* which = cam == &c.left ? "left" : "right";
    if (!(cam->fx > 0 && cam->fy > 0) || !std::isfinite(cam->fx) || !std::isfinite(cam->fy))
      return err(std::string(which) + ".fx/fy = " + fmt(cam->fx) + "/" + fmt(cam->fy) + " must be positive");
    if (!std::isfinite(cam->cx) || !std::isfinite(cam->cy))
      return err(std::string(which) + ".cx/cy must be finite");
    const std::size_t n = cam->distortion.size();
    if (n != 0 && n != 4 && n != 5 && n != 8 && n != 12 && n != 14)
      return err(std::string(which) + ".distortion has " + std::to_string(n) +
                 " values (OpenCV takes 4, 5, 8, 12 or 14)");
    for (double d : cam->distortion)
      if (!std::isfinite(d)) return err(std::string(which) + ".distortion must be finite");
  }
  const auto& R = c.rotation;
  for (double v : R)
    if (!std::isfinite(v)) return err("rotation must be finite");
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double dot = 0;
      for (int k = 0; k < 3; ++k) dot += R[i * 3 + k] * R[j * 3 + k];
      if (std::fabs(dot - (i == j ? 1.0 : 0.0)) > 1e-3) return err("rotation is not orthonormal");
    }
  const double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                     R[2] * (R[3] * R[7] - R[4] * R[6]);
  if (det < 0) return err("rotation has determinant -1 (a reflection)");
  for (double t : c.translation_m)
    if (!std::isfinite(t)) return err("translation must be finite");
  if (!(c.baseline_m() > 0)) return err("translation is zero (no baseline)");
  return Status::ok();
}

// --- Middlebury 2014 calib.txt ------------------------------------------------

Status parse_middlebury_calibration(const std::string& text, const std::string& name, StereoCalibration* out) {
  std::map<std::string, std::pair<std::string, int>> kv;  // key -> (value, line)
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const auto eq = t.find('=');
    if (eq == std::string::npos) return bad(name, "line " + std::to_string(lineno) + ": no '=' in \"" + t + "\"");
    kv[trim(t.substr(0, eq))] = {trim(t.substr(eq + 1)), lineno};
  }
  auto numbers = [&](const char* key, std::size_t count, std::vector<double>* v) -> Status {
    auto it = kv.find(key);
    if (it == kv.end()) return bad(name, std::string("missing key ") + key);
    if (!parse_numbers(it->second.first, v) || v->size() != count)
      return bad(name, "line " + std::to_string(it->second.second) + ": " + key + " must hold " +
                           std::to_string(count) + " numbers");
    return Status::ok();
  };
  std::vector<double> c0, c1, b, w, h;
  if (Status s = numbers("cam0", 9, &c0); !s) return s;
  if (Status s = numbers("cam1", 9, &c1); !s) return s;
  if (Status s = numbers("baseline", 1, &b); !s) return s;
  if (Status s = numbers("width", 1, &w); !s) return s;
  if (Status s = numbers("height", 1, &h); !s) return s;
  StereoCalibration c;
  c.source = name;
  if (!to_int(w[0], &c.width) || !to_int(h[0], &c.height))
    return bad(name, "width and height must be integers (at most 2147483647)");
  c.left = {c0[0], c0[4], c0[2], c0[5], {}};
  c.right = {c1[0], c1[4], c1[2], c1[5], {}};
  if (!(b[0] > 0)) return bad(name, "baseline = " + fmt(b[0]) + " must be positive (mm)");
  c.translation_m = {-b[0] / 1000.0, 0.0, 0.0};
  c.rectified = true;
  if (kv.count("doffs")) {
    std::vector<double> d;
    if (Status s = numbers("doffs", 1, &d); !s) return s;
    if (std::fabs(d[0] - (c.right.cx - c.left.cx)) > 1e-3)
      return bad(name, "doffs = " + fmt(d[0]) + " disagrees with cam1 - cam0 = " + fmt(c.right.cx - c.left.cx));
  }
  if (Status s = validate(c); !s) return {StatusCode::kBadFormat, s.message()};
  *out = c;
  return Status::ok();
}

Status read_middlebury_calibration(const std::string& path, StereoCalibration* out) {
  std::string text;
  if (Status s = read_text(path, &text); !s) return s;
  return parse_middlebury_calibration(text, path, out);
}

// --- KITTI calib_cam_to_cam.txt -----------------------------------------------

Status parse_kitti_calibration(const std::string& text, const std::string& name, StereoCalibration* out,
                               int left_camera, int right_camera, bool use_rectified) {
  if (left_camera < 0 || left_camera > 3 || right_camera < 0 || right_camera > 3 || left_camera == right_camera)
    return {StatusCode::kInvalidArgument, name + ": camera pair (" + std::to_string(left_camera) + ", " +
                                              std::to_string(right_camera) + ") must be two of 0..3"};
  std::map<std::string, std::pair<std::vector<double>, int>> kv;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string t = trim(line);
    if (t.empty()) continue;
    const auto colon = t.find(':');
    if (colon == std::string::npos) return bad(name, "line " + std::to_string(lineno) + ": no ':' in \"" + t + "\"");
    const std::string key = trim(t.substr(0, colon));
    if (key == "calib_time") continue;  // a date, not numbers
    std::vector<double> v;
    if (!parse_numbers(t.substr(colon + 1), &v))
      return bad(name, "line " + std::to_string(lineno) + ": " + key + " holds something other than numbers");
    kv[key] = {v, lineno};
  }
  auto get = [&](const std::string& key, std::size_t count, std::vector<double>* v) -> Status {
    auto it = kv.find(key);
    if (it == kv.end()) return bad(name, "missing key " + key);
    if (it->second.first.size() != count)
      return bad(name, "line " + std::to_string(it->second.second) + ": " + key + " must hold " +
                           std::to_string(count) + " numbers, not " + std::to_string(it->second.first.size()));
    *v = it->second.first;
    return Status::ok();
  };
  auto id = [](int i) {
    char b[4];
    std::snprintf(b, sizeof b, "%02d", i);
    return std::string(b);
  };
  const std::string L = id(left_camera), R = id(right_camera);
  StereoCalibration c;
  c.source = name;
  std::vector<double> size;
  if (use_rectified) {
    std::vector<double> pl, pr;
    if (Status s = get("S_rect_" + L, 2, &size); !s) return s;
    if (Status s = get("P_rect_" + L, 12, &pl); !s) return s;
    if (Status s = get("P_rect_" + R, 12, &pr); !s) return s;
    c.left = {pl[0], pl[5], pl[2], pl[6], {}};
    c.right = {pr[0], pr[5], pr[2], pr[6], {}};
    if (!(pl[0] > 0) || !(pr[0] > 0)) return bad(name, "P_rect focal lengths must be positive");
    // P_rect_0i = K [I | (t_i, 0, 0)]: P[3] = fx * t_i; the right camera's centre is
    // B to the right, B = (P_L[3] / fx_L) - (P_R[3] / fx_R).
    const double b = pl[3] / pl[0] - pr[3] / pr[0];
    c.translation_m = {-b, 0.0, 0.0};
    c.rectified = true;
    if (!(b > 0)) return bad(name, "P_rect_" + L + " and P_rect_" + R + " give no positive baseline");
  } else {
    std::vector<double> kl, kr, dl, dr, rl, rr, tl, tr;
    if (Status s = get("S_" + L, 2, &size); !s) return s;
    if (Status s = get("K_" + L, 9, &kl); !s) return s;
    if (Status s = get("K_" + R, 9, &kr); !s) return s;
    if (Status s = get("D_" + L, 5, &dl); !s) return s;
    if (Status s = get("D_" + R, 5, &dr); !s) return s;
    if (Status s = get("R_" + L, 9, &rl); !s) return s;
    if (Status s = get("R_" + R, 9, &rr); !s) return s;
    if (Status s = get("T_" + L, 3, &tl); !s) return s;
    if (Status s = get("T_" + R, 3, &tr); !s) return s;
    c.left = {kl[0], kl[4], kl[2], kl[5], dl};
    c.right = {kr[0], kr[4], kr[2], kr[5], dr};
    // X_i = R_0i X_0 + T_0i  =>  X_R = R_0R R_0L^T X_L + (T_0R - R_0R R_0L^T T_0L).
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double v = 0;
        for (int k = 0; k < 3; ++k) v += rr[i * 3 + k] * rl[j * 3 + k];
        c.rotation[i * 3 + j] = v;
      }
    for (int i = 0; i < 3; ++i) {
      double v = tr[i];
      for (int k = 0; k < 3; ++k) v -= c.rotation[i * 3 + k] * tl[k];
      c.translation_m[i] = v;
    }
  }
  if (!to_int(size[0], &c.width) || !to_int(size[1], &c.height))
    return bad(name, "image size must be integers (at most 2147483647)");
  if (Status s = validate(c); !s) return {StatusCode::kBadFormat, s.message()};
  *out = c;
  return Status::ok();
}

Status read_kitti_calibration(const std::string& path, StereoCalibration* out, int left_camera, int right_camera,
                              bool use_rectified) {
  std::string text;
  if (Status s = read_text(path, &text); !s) return s;
  return parse_kitti_calibration(text, path, out, left_camera, right_camera, use_rectified);
}

}  // namespace depthcue::stereo
