#include "depthcue/protocol/utf8.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>
#include <google/protobuf/reflection.h>

#include <cstdint>

namespace depthcue::protocol {
namespace {

namespace pb = google::protobuf;

// The length of the well-formed sequence that starts at p[i], or 0.
std::size_t sequence_length(const unsigned char* p, std::size_t n, std::size_t i) {
  const unsigned char c = p[i];
  std::size_t len = 0;
  std::uint32_t min = 0, cp = 0;
  if (c < 0x80) return 1;
  if ((c & 0xE0) == 0xC0) len = 2, cp = c & 0x1F, min = 0x80;
  else if ((c & 0xF0) == 0xE0) len = 3, cp = c & 0x0F, min = 0x800;
  else if ((c & 0xF8) == 0xF0) len = 4, cp = c & 0x07, min = 0x10000;
  else return 0;
  if (i + len > n) return 0;
  for (std::size_t k = 1; k < len; ++k) {
    if ((p[i + k] & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (p[i + k] & 0x3F);
  }
  if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return len;
}

bool fix(std::string* s) {
  if (is_valid_utf8(*s)) return false;
  *s = valid_utf8(*s);
  return true;
}

}  // namespace

bool is_valid_utf8(std::string_view text) {
  const auto* p = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t n = text.size();
  for (std::size_t i = 0; i < n;) {
    const std::size_t len = sequence_length(p, n, i);
    if (len == 0) return false;
    i += len;
  }
  return true;
}

std::string valid_utf8(std::string_view text, std::size_t max_bytes) {
  std::string out;
  const auto* p = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t n = text.size();
  for (std::size_t i = 0; i < n;) {
    const std::size_t len = sequence_length(p, n, i);
    const std::size_t take = len == 0 ? 1 : len;
    if (out.size() + take > max_bytes) break;
    if (len == 0) out += '?';
    else out.append(text.substr(i, len));
    i += take;
  }
  return out;
}

std::size_t make_strings_valid_utf8(pb::Message* m) {
  std::size_t changed = 0;
  const pb::Reflection* r = m->GetReflection();
  std::vector<const pb::FieldDescriptor*> fields;
  r->ListFields(*m, &fields);  // only the fields that are set (and every map entry)
  for (const pb::FieldDescriptor* f : fields) {
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_STRING && f->type() == pb::FieldDescriptor::TYPE_STRING) {
      if (f->is_repeated()) {
        for (int i = 0; i < r->FieldSize(*m, f); ++i) {
          std::string s = r->GetRepeatedString(*m, f, i);
          if (fix(&s)) {
            r->SetRepeatedString(m, f, i, std::move(s));
            ++changed;
          }
        }
      } else {
        std::string s = r->GetString(*m, f);
        if (fix(&s)) {
          r->SetString(m, f, std::move(s));
          ++changed;
        }
      }
    } else if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      if (f->is_repeated()) {
        for (int i = 0; i < r->FieldSize(*m, f); ++i) changed += make_strings_valid_utf8(r->MutableRepeatedMessage(m, f, i));
      } else {
        changed += make_strings_valid_utf8(r->MutableMessage(m, f));
      }
    }
  }
  return changed;
}

std::string serialize_for_peer(pb::Message* message) {
  make_strings_valid_utf8(message);
  return message->SerializeAsString();
}

}  // namespace depthcue::protocol
