// Middlebury calib.txt reader. See depthcue/io/middlebury_calib.h.
#include "depthcue/io/middlebury_calib.h"

#include <cmath>
#include <map>
#include <sstream>
#include <vector>

#include "depthcue/io/file.h"
#include "depthcue/parse_number.h"
#include "header_tokens.h"

namespace depthcue::io {
namespace {

std::string trim(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && detail::is_space(static_cast<std::uint8_t>(s[b]))) ++b;
  while (e > b && detail::is_space(static_cast<std::uint8_t>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

// "[a b c; d e f; g h i]" -> 9 numbers, row-major.
bool parse_matrix(const std::string& v, double m[9]) {
  std::string s = trim(v);
  if (s.size() < 2 || s.front() != '[' || s.back() != ']') return false;
  s = s.substr(1, s.size() - 2);
  std::vector<std::string> rows;
  std::string cur;
  for (char c : s) {
    if (c == ';') {
      rows.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  rows.push_back(cur);
  if (rows.size() != 3) return false;
  int k = 0;
  for (const auto& r : rows) {
    std::istringstream in(r);
    std::string t;
    int n = 0;
    while (in >> t) {
      if (n == 3 || !parse_number(t, &m[k]) || !std::isfinite(m[k])) return false;
      ++n;
      ++k;
    }
    if (n != 3) return false;
  }
  return true;
}

}  // namespace

CameraModel MiddleburyCalib::camera() const {
  CameraModel c;
  c.focal_length_px = static_cast<float>(focal_length_px);
  c.baseline_m = static_cast<float>(baseline_m);
  c.calibrated = true;
  return c;
}

Status parse_middlebury_calib(const std::string& text, const std::string& name, MiddleburyCalib* out) {
  std::map<std::string, std::pair<std::string, int>> kv;  // key -> (value, line)
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string l = trim(line);
    if (l.empty() || l[0] == '#') continue;
    const auto eq = l.find('=');
    if (eq == std::string::npos)
      return {StatusCode::kBadFormat, name + ":" + std::to_string(line_no) + ": expected key=value, got '" +
                                          detail::printable(l) + "'"};
    const std::string key = trim(l.substr(0, eq));
    if (kv.count(key))
      return {StatusCode::kBadFormat, name + ":" + std::to_string(line_no) + ": '" + key +
                                          "' appears twice (first on line " +
                                          std::to_string(kv[key].second) + ")"};
    kv[key] = {trim(l.substr(eq + 1)), line_no};
  }
  auto where = [&](const std::string& key) {
    return name + ":" + std::to_string(kv[key].second) + ": ";
  };
  auto number = [&](const std::string& key, double* v) -> Status {
    if (!parse_number(kv[key].first, v) || !std::isfinite(*v))
      return {StatusCode::kBadFormat,
              where(key) + key + " = '" + detail::printable(kv[key].first) + "' is not a number"};
    return Status::ok();
  };
  auto count = [&](const std::string& key, int* v) -> Status {
    if (!kv.count(key)) return Status::ok();
    std::int64_t n = 0;
    if (!detail::parse_count(kv[key].first, &n) || n > (1 << 20))
      return {StatusCode::kBadFormat, where(key) + key + " = '" + detail::printable(kv[key].first) +
                                          "' is not a non-negative integer"};
    *v = static_cast<int>(n);
    return Status::ok();
  };

  MiddleburyCalib c;
  if (!kv.count("cam0"))
    return {StatusCode::kBadFormat, name + ": no 'cam0=[...]' line (the left camera matrix); not a Middlebury calib.txt?"};
  if (!kv.count("baseline"))
    return {StatusCode::kBadFormat, name + ": no 'baseline=' line (mm)"};
  double cam0[9], cam1[9];
  if (!parse_matrix(kv["cam0"].first, cam0))
    return {StatusCode::kBadFormat, where("cam0") + "cam0 is not a 3x3 matrix '[fx 0 cx; 0 fy cy; 0 0 1]'"};
  c.focal_length_px = cam0[0];
  if (!(c.focal_length_px > 0))
    return {StatusCode::kBadFormat, where("cam0") + "cam0 focal length " + std::to_string(cam0[0]) +
                                        " px is not positive"};
  double baseline_mm = 0;
  if (Status s = number("baseline", &baseline_mm); !s) return s;
  if (!(baseline_mm > 0))
    return {StatusCode::kBadFormat, where("baseline") + "baseline " + std::to_string(baseline_mm) +
                                        " mm is not positive"};
  c.baseline_m = baseline_mm / 1000.0;
  if (kv.count("doffs")) {
    if (Status s = number("doffs", &c.doffs_px); !s) return s;
  } else if (kv.count("cam1")) {
    if (!parse_matrix(kv["cam1"].first, cam1))
      return {StatusCode::kBadFormat, where("cam1") + "cam1 is not a 3x3 matrix"};
    c.doffs_px = cam1[2] - cam0[2];
  }
  if (Status s = count("width", &c.width); !s) return s;
  if (Status s = count("height", &c.height); !s) return s;
  if (Status s = count("ndisp", &c.ndisp); !s) return s;
  *out = c;
  return Status::ok();
}

Status read_middlebury_calib(const std::string& path, MiddleburyCalib* out) {
  std::vector<std::uint8_t> bytes;
  if (Status s = read_file(path, &bytes, 1 << 20); !s) return s;
  return parse_middlebury_calib(std::string(bytes.begin(), bytes.end()), path, out);
}

}  // namespace depthcue::io
