// The protocol adapter (depthcue/protocol/adapter.h), part 2: the configuration's
// dotted paths, found by reflection over v1::Configuration (is_config_path,
// config_leaf_paths, changed_paths), partial updates by path (apply_update), and the
// `a.b=c` assignment language of depthcue-ctl and the SDK (parse_assignment,
// get_value_text). The conversions are adapter.cpp.
#include "depthcue/protocol/adapter.h"

#include <google/protobuf/util/field_mask_util.h>
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "adapter_internal.h"

namespace depthcue::protocol {

namespace pb = google::protobuf;
using pb::util::FieldMaskUtil;
using namespace adapter_internal;

namespace {

// Walks a dotted path; null if it names no field.
bool resolve_path(const std::string& path, std::vector<const pb::FieldDescriptor*>* fds) {
  fds->clear();
  // FieldMaskUtil skips empty parts: "focus..distance_m" would name
  // focus.distance_m, and "." no field at all (an empty *fds, which callers
  // take the last of). A path with an empty part names nothing here.
  if (path.empty() || path.front() == '.' || path.back() == '.' || path.find("..") != std::string::npos)
    return false;
  return FieldMaskUtil::GetFieldDescriptors(v1::Configuration::descriptor(), path, fds) && !fds->empty();
}

// The calibration is one value (replaced whole, present or not), not a group of
// leaves: its path is a leaf of its own.
bool is_whole_value(const pb::FieldDescriptor* f) {
  return f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE && !f->is_repeated() &&
         f->message_type() == v1::StereoCalibration::descriptor();
}

constexpr const char* kCalibrationHint =
    "the calibration is installed whole from a file: depthcue-ctl calibration load FILE (or calibration clear)";

bool is_calibration_path(const std::string& path) {
  return path == "calibration" || path.rfind("calibration.", 0) == 0;
}
bool is_previous_calibration_path(const std::string& path) {
  return path == "previous_calibration" || path.rfind("previous_calibration.", 0) == 0;
}

// Whether two optional calibrations are the same value (both absent, or equal
// in every field as the protocol carries them).
bool same_calibration_value(const std::optional<stereo::StereoCalibration>& a,
                            const std::optional<stereo::StereoCalibration>& b) {
  if (a.has_value() != b.has_value()) return false;
  if (!a) return true;
  DeviceConfig da, db;
  da.calibration = a;
  db.calibration = b;
  v1::Configuration pa, pb;
  to_proto(da, &pa);
  to_proto(db, &pb);
  return pa.calibration().SerializeAsString() == pb.calibration().SerializeAsString();
}

void collect_leaves(const pb::Descriptor* d, const std::string& prefix, std::vector<std::string>* out) {
  for (int i = 0; i < d->field_count(); ++i) {
    const auto* f = d->field(i);
    const std::string p = prefix.empty() ? f->name() : prefix + "." + f->name();
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE && !f->is_repeated() && !is_whole_value(f))
      collect_leaves(f->message_type(), p, out);
    else
      out->push_back(p);
  }
}

std::string group_names() {
  std::string s;
  const auto* d = v1::Configuration::descriptor();
  for (int i = 0; i < d->field_count(); ++i) s += (i ? ", " : "") + d->field(i)->name();
  return s;
}

std::string lower(std::string s) {
  for (auto& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

std::string enum_short_name(const pb::EnumValueDescriptor* v) {
  // FOCUS_MODE_DISTANCE -> distance: strip the type's prefix (its name in UPPER_SNAKE).
  std::string type;
  for (char ch : v->type()->name()) {
    if (std::isupper(static_cast<unsigned char>(ch)) && !type.empty()) type += '_';
    type += static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  }
  std::string n = v->name();
  if (n.compare(0, type.size() + 1, type + "_") == 0) n = n.substr(type.size() + 1);
  return lower(n);
}

std::string enum_choices(const pb::EnumDescriptor* e) {
  std::string s;
  for (int i = 1; i < e->value_count(); ++i) s += (i > 1 ? ", " : "") + enum_short_name(e->value(i));
  return s;
}

bool parse_float_text(const std::string& t, float* out) {
  if (t.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const float v = std::strtof(t.c_str(), &end);
  if (end == t.c_str() || *end != '\0') return false;
  *out = v;  // out-of-range values become +-inf: the device's validation names them
  return true;
}

bool parse_bool_text(const std::string& t, bool* out) {
  const std::string l = lower(t);
  if (l == "on" || l == "true" || l == "1" || l == "yes") *out = true;
  else if (l == "off" || l == "false" || l == "0" || l == "no") *out = false;
  else return false;
  return true;
}

pb::Message* walk_mutable(pb::Message* m, const std::vector<const pb::FieldDescriptor*>& fds) {
  for (std::size_t i = 0; i + 1 < fds.size(); ++i) m = m->GetReflection()->MutableMessage(m, fds[i]);
  return m;
}
const pb::Message* walk(const pb::Message* m, const std::vector<const pb::FieldDescriptor*>& fds) {
  for (std::size_t i = 0; i + 1 < fds.size(); ++i) m = &m->GetReflection()->GetMessage(*m, fds[i]);
  return m;
}

std::string leaf_text(const pb::Message& m, const pb::FieldDescriptor* f) {
  const auto* r = m.GetReflection();
  if (is_whole_value(f)) {
    if (!r->HasField(m, f)) return "none";
    std::string s;
    (void)pb::util::MessageToJsonString(r->GetMessage(m, f), &s, print_options(false));
    return s;
  }
  if (f->is_repeated()) {
    std::string s;
    for (int i = 0; i < r->FieldSize(m, f); ++i) {
      if (i) s += ",";
      if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_FLOAT) s += format_float(r->GetRepeatedFloat(m, f, i));
    }
    return s;
  }
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_FLOAT: return format_float(r->GetFloat(m, f));
    case pb::FieldDescriptor::CPPTYPE_DOUBLE: return format_float(r->GetDouble(m, f));
    case pb::FieldDescriptor::CPPTYPE_UINT32: return std::to_string(r->GetUInt32(m, f));
    case pb::FieldDescriptor::CPPTYPE_INT32: return std::to_string(r->GetInt32(m, f));
    case pb::FieldDescriptor::CPPTYPE_UINT64: return std::to_string(r->GetUInt64(m, f));
    case pb::FieldDescriptor::CPPTYPE_BOOL: return r->GetBool(m, f) ? "on" : "off";
    case pb::FieldDescriptor::CPPTYPE_ENUM: {
      const auto* v = r->GetEnum(m, f);
      return v ? enum_short_name(v) : std::to_string(r->GetEnumValue(m, f));
    }
    case pb::FieldDescriptor::CPPTYPE_STRING: return r->GetString(m, f);
    default: return "?";
  }
}

}  // namespace

std::vector<std::string> config_leaf_paths() {
  std::vector<std::string> out;
  collect_leaves(v1::Configuration::descriptor(), "", &out);
  return out;
}

bool is_config_path(const std::string& path) {
  std::vector<const pb::FieldDescriptor*> fds;
  return resolve_path(path, &fds);
}

std::vector<std::string> changed_paths(const DeviceConfig& a, const DeviceConfig& b) {
  v1::Configuration pa, pb_;
  to_proto(a, &pa);
  to_proto(b, &pb_);
  std::vector<std::string> out;
  for (const auto& path : config_leaf_paths()) {
    std::vector<const pb::FieldDescriptor*> fds;
    resolve_path(path, &fds);
    const std::string ta = leaf_text(*walk(&pa, fds), fds.back());
    const std::string tb = leaf_text(*walk(&pb_, fds), fds.back());
    if (ta != tb) out.push_back(path);
  }
  return out;
}

Status apply_update(const DeviceConfig& current, const v1::SetConfigRequest& req, DeviceConfig* next,
                    std::vector<std::string>* changed, std::string* field) {
  if (req.update_mask().paths_size() == 0)
    return bad_field(field, "set_config.update_mask",
                     "set_config.update_mask is empty: name the configuration fields to change");
  for (const auto& path : req.update_mask().paths()) {
    if (!is_config_path(path))
      return bad_field(field, bounded_text(path, kMaxResultFieldBytes),
                       quoted_path(path) + " is not a configuration field (groups: " + group_names() + ")");
    if (path.rfind("calibration.", 0) == 0)
      return bad_field(field, bounded_text(path, kMaxResultFieldBytes),
                       quoted_path(path) + ": the calibration is replaced whole (name 'calibration' in the update mask)");
    if (is_previous_calibration_path(path))
      return bad_field(field, bounded_text(path, kMaxResultFieldBytes),
                       quoted_path(path) + " is kept by the device (the calibration the last change of 'calibration' "
                                           "replaced): roll back by installing it (depthcue-ctl calibration rollback)");
  }
  v1::Configuration merged;
  to_proto(current, &merged);
  FieldMaskUtil::MergeOptions opt;
  opt.set_replace_message_fields(true);
  opt.set_replace_repeated_fields(true);
  FieldMaskUtil::MergeMessageTo(req.config(), req.update_mask(), opt, &merged);
  DeviceConfig n;
  Status s = from_proto(merged, &n, field);
  if (!s.is_ok()) return s;
  // A new calibration keeps the one it replaces, for a rollback.
  if (!same_calibration_value(current.calibration, n.calibration)) n.previous_calibration = current.calibration;
  s = validate(n, field);
  if (!s.is_ok()) return s;
  if (changed) *changed = changed_paths(current, n);
  *next = n;
  return Status::ok();
}

Status parse_assignment(const std::string& assignment, ConfigUpdate* update) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    return {StatusCode::kInvalidArgument, "'" + assignment + "' is not KEY=VALUE (e.g. focus.distance_m=3)"};
  const std::string path = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  if (is_calibration_path(path) || is_previous_calibration_path(path))
    return {StatusCode::kInvalidArgument, "'" + path + "' cannot be set as text: " + kCalibrationHint};
  std::vector<const pb::FieldDescriptor*> fds;
  if (!resolve_path(path, &fds))
    return {StatusCode::kInvalidArgument,
            quoted_path(path) + " is not a configuration field (groups: " + group_names() + ")"};
  const pb::FieldDescriptor* leaf = fds.back();
  if (leaf->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
    std::vector<std::string> leaves;
    collect_leaves(leaf->message_type(), path, &leaves);
    std::string list;
    for (const auto& l : leaves) list += (list.empty() ? "" : ", ") + l;
    return {StatusCode::kInvalidArgument, "'" + path + "' is a group; set its fields: " + list};
  }
  v1::Configuration proto;
  to_proto(update->values, &proto);
  pb::Message* m = walk_mutable(&proto, fds);
  const auto* r = m->GetReflection();
  auto bad = [&](const std::string& what) {
    return Status{StatusCode::kInvalidArgument, path + " = '" + value + "' is not " + what};
  };
  if (leaf->is_repeated()) {
    if (leaf->cpp_type() != pb::FieldDescriptor::CPPTYPE_FLOAT) return bad("settable as text");
    r->ClearField(m, leaf);
    std::size_t start = 0;
    while (start <= value.size()) {
      const auto comma = value.find(',', start);
      const std::string item = value.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      float v = 0;
      if (!parse_float_text(item, &v)) return bad("a comma-separated list of numbers");
      r->AddFloat(m, leaf, v);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
  } else {
    switch (leaf->cpp_type()) {
      case pb::FieldDescriptor::CPPTYPE_FLOAT: {
        float v = 0;
        if (!parse_float_text(value, &v)) return bad("a number");
        r->SetFloat(m, leaf, v);
        break;
      }
      case pb::FieldDescriptor::CPPTYPE_UINT32: {
        if (value.empty() || value.size() > 10 || value.find_first_not_of("0123456789") != std::string::npos)
          return bad("a non-negative integer");
        const unsigned long long v = std::strtoull(value.c_str(), nullptr, 10);
        if (v > 0xffffffffull) return bad("a 32-bit non-negative integer");
        r->SetUInt32(m, leaf, static_cast<std::uint32_t>(v));
        break;
      }
      case pb::FieldDescriptor::CPPTYPE_BOOL: {
        bool v = false;
        if (!parse_bool_text(value, &v)) return bad("on or off");
        r->SetBool(m, leaf, v);
        break;
      }
      case pb::FieldDescriptor::CPPTYPE_ENUM: {
        const auto* e = leaf->enum_type();
        const pb::EnumValueDescriptor* found = nullptr;
        for (int i = 1; i < e->value_count(); ++i) {
          const auto* v = e->value(i);
          if (lower(value) == enum_short_name(v) || value == v->name()) found = v;
        }
        if (!found) return bad("one of " + enum_choices(e));
        r->SetEnumValue(m, leaf, found->number());
        break;
      }
      default:
        return bad("settable as text");
    }
  }
  DeviceConfig values;
  std::string field;
  Status s = from_proto(proto, &values, &field);
  if (!s.is_ok()) return s;
  update->values = values;
  if (std::find(update->paths.begin(), update->paths.end(), path) == update->paths.end())
    update->paths.push_back(path);
  return Status::ok();
}

Status get_value_text(const DeviceConfig& c, const std::string& path, std::string* text) {
  v1::Configuration proto;
  to_proto(c, &proto);
  if (path.empty()) {
    *text = message_to_json(proto, true);
    return Status::ok();
  }
  std::vector<const pb::FieldDescriptor*> fds;
  if (!resolve_path(path, &fds))
    return {StatusCode::kNotFound, quoted_path(path) + " is not a configuration field (groups: " + group_names() + ")"};
  if ((is_calibration_path(path) && !c.calibration) || (is_previous_calibration_path(path) && !c.previous_calibration)) {
    *text = "none";
    return Status::ok();
  }
  const pb::Message* m = walk(&proto, fds);
  if (is_whole_value(fds.back())) {
    *text = leaf_text(*m, fds.back());
    return Status::ok();
  }
  const auto* leaf = fds.back();
  if (leaf->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE && !leaf->is_repeated()) {
    *text = message_to_json(m->GetReflection()->GetMessage(*m, leaf), false);
    return Status::ok();
  }
  *text = leaf_text(*m, leaf);
  return Status::ok();
}

}  // namespace depthcue::protocol
