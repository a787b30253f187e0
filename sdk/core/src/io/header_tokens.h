// Private: a tokenizer for the text headers of PFM and Netpbm files.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

namespace depthcue::io::detail {

inline bool is_space(std::uint8_t c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

/// Reads whitespace-separated tokens from the start of a buffer. With
/// `comments`, '#' starts a comment that runs to the end of the line (Netpbm).
class HeaderTokens {
 public:
  HeaderTokens(const std::uint8_t* data, std::size_t size, bool comments)
      : data_(data), size_(size), comments_(comments) {}

  /// The next token (at most 64 bytes), or false at the end of the buffer or
  /// when the token is too long to be a header field.
  bool next(std::string* token) {
    while (pos_ < size_) {
      if (is_space(data_[pos_])) {
        ++pos_;
      } else if (comments_ && data_[pos_] == '#') {
        while (pos_ < size_ && data_[pos_] != '\n' && data_[pos_] != '\r') ++pos_;
      } else {
        break;
      }
    }
    token->clear();
    while (pos_ < size_ && !is_space(data_[pos_]) && !(comments_ && data_[pos_] == '#')) {
      if (token->size() >= 64) return false;
      token->push_back(static_cast<char>(data_[pos_++]));
    }
    return !token->empty();
  }
  /// After the last header field: exactly one whitespace byte, then the data.
  bool skip_one_space() {
    if (pos_ < size_ && is_space(data_[pos_])) {
      ++pos_;
      return true;
    }
    return false;
  }
  std::size_t pos() const { return pos_; }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  bool comments_;
  std::size_t pos_ = 0;
};

/// A non-negative decimal integer made of digits only, at most 10 digits.
inline bool parse_count(const std::string& t, std::int64_t* v) {
  if (t.empty() || t.size() > 10) return false;
  std::int64_t r = 0;
  for (char c : t) {
    if (c < '0' || c > '9') return false;
    r = r * 10 + (c - '0');
  }
  *v = r;
  return true;
}

/// A short, printable rendering of a token for error messages.
inline std::string printable(const std::string& t) {
  std::string s;
  for (char c : t.substr(0, 16)) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (u >= 32 && u < 127) {
      s.push_back(c);
    } else {
      static const char* hex = "0123456789abcdef";
      s += "\\x";
      s.push_back(hex[u >> 4]);
      s.push_back(hex[u & 15]);
    }
  }
  return s;
}

inline bool host_is_little_endian() {
  const std::uint16_t one = 1;
  std::uint8_t b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

}  // namespace depthcue::io::detail
