// depthcue: text that crosses the protocol boundary as valid UTF-8.
//
// A proto3 `string` must hold valid UTF-8: a peer that parses a message with a
// string that is not refuses the whole message ("does not parse"). Text the
// device sends often holds bytes it did not choose: a config file's content
// quoted in an error, a client's name cut at a length limit, a file name. Every
// message the device sends therefore goes through serialize_for_peer(), which
// repairs every string field of the message (nested messages, repeated fields
// and maps included) before serialising it.
//
// Thread-safety: reentrant.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <string_view>

namespace google::protobuf {
class Message;
}

namespace depthcue::protocol {

/// Whether `text` is well-formed UTF-8 (no overlong forms, no surrogates, no
/// code point above U+10FFFF).
bool is_valid_utf8(std::string_view text);

/// `text` as valid UTF-8: every byte that does not begin a well-formed sequence
/// becomes '?'; at most `max_bytes`, cut on a character boundary (never inside a
/// multi-byte character).
std::string valid_utf8(std::string_view text, std::size_t max_bytes = std::numeric_limits<std::size_t>::max());

/// Repairs, in place, every string field of `message` and of the messages it
/// holds (as valid_utf8() does). `bytes` fields are left alone. Returns how many
/// fields it changed.
std::size_t make_strings_valid_utf8(google::protobuf::Message* message);

/// make_strings_valid_utf8(), then SerializeAsString(): what every message a
/// device sends goes through.
std::string serialize_for_peer(google::protobuf::Message* message);

}  // namespace depthcue::protocol
