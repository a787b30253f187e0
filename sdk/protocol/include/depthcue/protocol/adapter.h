// depthcue: the one adapter between the generated protocol types (depthcue.v1,
// protoc) and the domain types (depthcue::Params, depthcue::protocol::*). The
// device service and the host SDK convert through these functions only.
//
// Every from_proto checks what the domain type cannot hold (an enum value that
// does not exist, more than 8 gains) and answers kInvalidArgument naming the
// dotted path; range checks are validate()'s (types.h).
//
// Thread-safety: reentrant.
#pragma once

#include <string>
#include <vector>

#include "depthcue/protocol/types.h"
#include "depthcue/v1/common.pb.h"
#include "depthcue/v1/config.pb.h"
#include "depthcue/v1/control.pb.h"
#include "depthcue/v1/stream.pb.h"

namespace depthcue::protocol {

// --- configuration -------------------------------------------------------
void to_proto(const DeviceConfig& c, v1::Configuration* out);
/// *field names the offending path on error.
Status from_proto(const v1::Configuration& in, DeviceConfig* out, std::string* field = nullptr);

/// A partial update on the wire: the values and the paths as a FieldMask.
void to_proto(const ConfigUpdate& u, v1::SetConfigRequest* out);
/// The device side of a partial update: checks every path of the mask (an
/// unknown one is refused, naming it), merges the named fields of the request
/// into `current`, converts and validates the result as a whole. On success
/// *next is the new configuration and *changed the leaf paths whose values differ.
/// On failure nothing is written to *next.
Status apply_update(const DeviceConfig& current, const v1::SetConfigRequest& req, DeviceConfig* next,
                    std::vector<std::string>* changed, std::string* field);
/// The leaf paths whose values differ between a and b ("focus.distance_m", ...).
std::vector<std::string> changed_paths(const DeviceConfig& a, const DeviceConfig& b);

/// Every leaf path of the configuration, in schema order (for `depthcue-ctl get`
/// and the documentation).
std::vector<std::string> config_leaf_paths();
/// True if `path` names a field (a leaf or a group) of the configuration.
bool is_config_path(const std::string& path);

/// Text form of one assignment, "PATH=VALUE" (the CLI's `set`): PATH is a dotted
/// leaf path, VALUE is parsed by the field's type: numbers (nan and inf included:
/// the device judges ranges), booleans (on/off, true/false, 1/0, yes/no), enum
/// names without their prefix (focus.mode=disparity, stereo.source=ground_truth),
/// and comma-separated lists for contrast.gamma. Adds the value and the path to
/// *update. Errors name the path and the text.
Status parse_assignment(const std::string& assignment, ConfigUpdate* update);
/// The value at `path` as text (a leaf: its value; a group: its JSON object;
/// empty path: the whole configuration as JSON).
Status get_value_text(const DeviceConfig& c, const std::string& path, std::string* text);

/// Protobuf JSON with the proto field names ("focus": {"distance_m": 5}), every
/// field printed.
std::string to_json(const DeviceConfig& c, bool pretty = true);

/// The config file (PersistedConfig as JSON). Missing keys take the defaults,
/// unknown keys and bad values are errors naming them.
std::string persisted_config_to_json(const DeviceConfig& c, const std::string& saved_at_utc);
Status persisted_config_from_json(const std::string& json, DeviceConfig* out);

// --- results ----------------------------------------------------------------
void to_proto(const Result& r, v1::Result* out);
Result from_proto(const v1::Result& in);

// --- device description ------------------------------------------------------
void to_proto(const DeviceIdentity& d, v1::DeviceIdentity* out);
void from_proto(const v1::DeviceIdentity& in, DeviceIdentity* out);
void to_proto(const Capabilities& c, v1::Capabilities* out);
void from_proto(const v1::Capabilities& in, Capabilities* out);
void to_proto(const DeviceInfo& d, v1::GetInfoResponse* out);
void from_proto(const v1::GetInfoResponse& in, DeviceInfo* out);

// --- streams -------------------------------------------------------------------
void to_proto(const SubscribeOptions& o, v1::SubscribeRequest* out);
/// Unknown enum values are kInvalidArgument naming "subscribe.stream"/"subscribe.codec".
Status from_proto(const v1::SubscribeRequest& in, SubscribeOptions* out, std::string* field);
void to_proto(const FrameMeta& m, v1::FrameHeader* out);
/// Checks the enums and then check_frame_meta().
Status from_proto(const v1::FrameHeader& in, FrameMeta* out, std::uint64_t max_frame_bytes);

// --- statistics and events -------------------------------------------------------
void to_proto(const Statistics& s, v1::Statistics* out);
void from_proto(const v1::Statistics& in, Statistics* out);
/// The host SDK's own events (kFrozen, kLate, kStalled) have no wire form: only
/// their sequence and time are set.
void to_proto(const Event& e, v1::Event* out);
/// kBadFormat for an event of a kind this side does not know (a newer minor).
Status from_proto(const v1::Event& in, Event* out);

/// Protobuf JSON (proto field names) of the domain values, for `--json` output.
std::string to_json(const Statistics& s);
std::string to_json(const DeviceInfo& d);
std::string to_json(const FrameMeta& m);
std::string to_json(const Event& e);
/// Any generated message as compact protobuf JSON (proto field names).
std::string message_to_json(const google::protobuf::Message& m, bool pretty = false);

// --- enums, one table each -----------------------------------------------------
v1::StreamKind to_proto(StreamKind s);
v1::Codec to_proto(Codec c);
v1::DisparitySource to_proto(DisparitySource s);
bool from_proto(v1::StreamKind in, StreamKind* out);
bool from_proto(v1::Codec in, Codec* out);
bool from_proto(v1::DisparitySource in, DisparitySource* out);

}  // namespace depthcue::protocol
