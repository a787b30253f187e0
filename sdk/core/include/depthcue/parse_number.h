// Numbers from text that must be a number and nothing else: configuration values,
// command-line options, file header fields. Each takes the whole string or fails.
//
// Thread-safety: pure functions (errno is per thread).
#pragma once

#include <cerrno>
#include <cstdlib>
#include <string>

namespace depthcue {

/// `text` as a decimal integer, all of it (std::strtoll's syntax: leading white
/// space and a sign allowed). False, leaving *out alone, when `text` is empty, has
/// anything after the digits, or is out of long long's range.
inline bool parse_integer(const std::string& text, long long* out) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (errno != 0 || end != text.c_str() + text.size()) return false;
  *out = v;
  return true;
}

/// `text` as a floating-point number, all of it (std::strtod's syntax, so "inf" and
/// "nan" too: a caller that wants a finite value checks std::isfinite). False,
/// leaving *out alone, when `text` is empty, has anything after the number, or is
/// out of double's range (ERANGE).
inline bool parse_number(const std::string& text, double* out) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (errno != 0 || end != text.c_str() + text.size()) return false;
  *out = v;
  return true;
}

}  // namespace depthcue
