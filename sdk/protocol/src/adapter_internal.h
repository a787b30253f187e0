// Helpers the two halves of the protocol adapter share (adapter.cpp: the
// conversions; config_paths.cpp: the configuration paths). Private to sdk/protocol.
#pragma once

#include <google/protobuf/util/json_util.h>

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "depthcue/protocol/utf8.h"
#include "depthcue/status.h"

namespace depthcue::protocol::adapter_internal {

// The longest Result.message and Result.field the device sends, in bytes.
constexpr std::size_t kMaxResultMessageBytes = 4096;
constexpr std::size_t kMaxResultFieldBytes = 256;

// `text` cut to at most `max_bytes` on a character boundary, "..." marking a cut.
inline std::string bounded_text(const std::string& text, std::size_t max_bytes) {
  if (text.size() <= max_bytes) return text;
  return valid_utf8(text, max_bytes - 3) + "...";
}

// A configuration path quoted in a refusal: short ones whole, long ones by their
// first 64 bytes and their length (a peer's 500 kB path is not echoed back).
inline std::string quoted_path(const std::string& path) {
  if (path.size() <= 128) return "'" + path + "'";
  return "'" + valid_utf8(path, 64) + "...' (" + std::to_string(path.size()) + " bytes)";
}

inline Status bad_field(std::string* field, const std::string& path, const std::string& msg) {
  if (field) *field = path;
  return {StatusCode::kInvalidArgument, msg};
}

// A calibration's refusal (which names "calibration...") for one kept at another
// path ("previous_calibration"): the field and the text's leading path name it.
inline Status rename_calibration_field(const Status& s, const std::string& path, std::string* field) {
  const std::string from = "calibration";
  std::string text = s.message();
  if (text.rfind(from, 0) == 0) text = path + text.substr(from.size());
  if (field) *field = (field->rfind(from, 0) == 0) ? path + field->substr(from.size()) : path;
  return {s.code(), text};
}

/// The shortest text (%g, 6 to 9 digits) that reads back as the same float.
inline std::string format_float(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  for (int prec = 6; prec <= 9; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    if (static_cast<float>(std::strtod(buf, nullptr)) == static_cast<float>(v)) break;
  }
  return buf;
}

/// JSON as the protocol prints it: field names as in the .proto, every field.
inline google::protobuf::util::JsonPrintOptions print_options(bool pretty) {
  google::protobuf::util::JsonPrintOptions o;
  o.add_whitespace = pretty;
  o.always_print_primitive_fields = true;
  o.preserve_proto_field_names = true;
  return o;
}

}  // namespace depthcue::protocol::adapter_internal
