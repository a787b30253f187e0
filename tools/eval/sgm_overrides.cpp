#include "sgm_overrides.h"

#include <cerrno>
#include <climits>
#include <cstdlib>

namespace depthcue::eval {

bool parse_decimal_int(const std::string& s, int* v) {
  if (s.empty() || s.find_first_not_of("-0123456789") != std::string::npos) return false;
  char* end = nullptr;
  errno = 0;
  const long x = std::strtol(s.c_str(), &end, 10);
  if (*end != '\0' || errno == ERANGE || x < INT_MIN || x > INT_MAX) return false;
  *v = static_cast<int>(x);
  return true;
}

namespace {

bool parse_bool(const std::string& s, bool* v) {
  if (s == "1" || s == "true" || s == "on") *v = true;
  else if (s == "0" || s == "false" || s == "off") *v = false;
  else return false;
  return true;
}

}  // namespace

const std::vector<std::string>& sgm_field_keys() {
  static const std::vector<std::string> keys = {
      "p1", "p2", "adaptive_p2", "adaptive_p2_scale", "uniqueness_ratio", "u", "lr_check", "lr_max_diff",
      "speckle_window", "speckle_range", "median", "subpixel", "paths", "census"};
  return keys;
}

std::string set_sgm_field(stereo::SgmParams* p, const std::string& key, const std::string& value) {
  if (key == "census") {
    if (value == "9x7") p->census = stereo::CensusType::k9x7;
    else if (value == "cs9x7") p->census = stereo::CensusType::kCenterSymmetric9x7;
    else return "census: must be 9x7 or cs9x7, not \"" + value + "\"";
    return "";
  }
  bool* flag = key == "adaptive_p2" ? &p->adaptive_p2
               : key == "lr_check"  ? &p->lr_check
               : key == "median"    ? &p->median
               : key == "subpixel"  ? &p->subpixel
                                    : nullptr;
  if (flag) return parse_bool(value, flag) ? "" : key + ": must be 0/1, true/false or on/off, not \"" + value + "\"";
  int* field = key == "p1"                                  ? &p->p1
               : key == "p2"                                ? &p->p2
               : key == "adaptive_p2_scale"                 ? &p->adaptive_p2_scale
               : key == "uniqueness_ratio" || key == "u"    ? &p->uniqueness_ratio
               : key == "lr_max_diff"                       ? &p->lr_max_diff
               : key == "speckle_window"                    ? &p->speckle_window
               : key == "speckle_range"                     ? &p->speckle_range
               : key == "paths"                             ? &p->paths
                                                            : nullptr;
  if (!field) return "unknown key " + key;
  return parse_decimal_int(value, field) ? "" : key + ": not an integer: \"" + value + "\"";
}

std::string apply_sgm_overrides(const std::string& list, stereo::SgmParams* p) {
  std::size_t a = 0;
  while (a <= list.size()) {
    const std::size_t b = list.find(',', a);
    const std::string kv = list.substr(a, b == std::string::npos ? std::string::npos : b - a);
    if (!kv.empty()) {
      const std::size_t eq = kv.find('=');
      if (eq == std::string::npos || eq == 0) return "expected key=value, got \"" + kv + "\"";
      if (std::string e = set_sgm_field(p, kv.substr(0, eq), kv.substr(eq + 1)); !e.empty()) return e;
    }
    if (b == std::string::npos) break;
    a = b + 1;
  }
  const Status s = stereo::validate(*p);
  return s.is_ok() ? "" : s.message();
}

}  // namespace depthcue::eval
