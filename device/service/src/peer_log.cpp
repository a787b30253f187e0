#include "depthcue/device/peer_log.h"

#include <spdlog/pattern_formatter.h>

#include <algorithm>
#include <cstdio>

#include "depthcue/protocol/utf8.h"

namespace depthcue::device {
namespace {

// %v, escaped.
class EscapedPayload final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&, spdlog::memory_buf_t& dest) override {
    const std::string e = log_escape(std::string_view(msg.payload.data(), msg.payload.size()));
    dest.append(e.data(), e.data() + e.size());
  }
  std::unique_ptr<custom_flag_formatter> clone() const override { return std::make_unique<EscapedPayload>(); }
};

}  // namespace

std::string log_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x80) {
      // A well-formed multi-byte character stays; any other byte is escaped.
      std::size_t len = (c & 0xE0) == 0xC0 ? 2 : (c & 0xF0) == 0xE0 ? 3 : (c & 0xF8) == 0xF0 ? 4 : 0;
      if (len > 0 && i + len <= text.size() && protocol::is_valid_utf8(text.substr(i, len))) {
        out.append(text.substr(i, len));
        i += len;
        continue;
      }
    }
    switch (c) {
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      case '\\': out += "\\\\"; break;
      default:
        if (c < 0x20 || c == 0x7f || c >= 0x80) {
          char b[5];
          std::snprintf(b, sizeof b, "\\x%02x", c);
          out += b;
        } else {
          out += static_cast<char>(c);
        }
    }
    ++i;
  }
  return out;
}

std::unique_ptr<spdlog::formatter> make_escaping_formatter(const std::string& pattern) {
  // %v becomes the escaped flag; a literal %% stays.
  std::string p;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] == '%' && i + 1 < pattern.size()) {
      p += pattern[i];
      p += pattern[i + 1] == 'v' ? '*' : pattern[i + 1];
      ++i;
    } else {
      p += pattern[i];
    }
  }
  auto f = std::make_unique<spdlog::pattern_formatter>();
  f->add_flag<EscapedPayload>('*').set_pattern(p);
  return f;
}

LogRateLimiter::LogRateLimiter(double per_s, double burst)
    : per_s_(per_s), burst_(burst), tokens_(burst), at_(std::chrono::steady_clock::now()) {}

void LogRateLimiter::set_rate(double per_s, double burst) {
  std::lock_guard<std::mutex> lock(mu_);
  per_s_ = per_s;
  burst_ = burst;
  tokens_ = burst;
  at_ = std::chrono::steady_clock::now();
}

LogRateLimiter::Rate LogRateLimiter::rate() const {
  std::lock_guard<std::mutex> lock(mu_);
  return {per_s_, burst_};
}

bool LogRateLimiter::admit(std::uint64_t* suppressed) {
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = std::chrono::steady_clock::now();
  tokens_ = std::min(burst_, tokens_ + per_s_ * std::chrono::duration<double>(now - at_).count());
  at_ = now;
  *suppressed = 0;
  if (tokens_ < 1) {
    ++suppressed_;
    return false;
  }
  tokens_ -= 1;
  *suppressed = suppressed_;
  suppressed_ = 0;
  return true;
}

LogRateLimiter& peer_log_limiter() {
  static LogRateLimiter limiter(kPeerLogRate.per_s, kPeerLogRate.burst);
  return limiter;
}

}  // namespace depthcue::device
