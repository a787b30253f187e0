// depthcue: logging what peers cause, so that a peer can neither forge log
// lines nor flood the log (docs/SECURITY.md).
//
//   escaped text   make_escaping_formatter() formats a message with every control
//                  character (a newline, an ANSI escape) and every byte that is not
//                  UTF-8 written as \n, \xNN, ...: text a peer sent (a refused path,
//                  a client name, a config file's bytes in an error) cannot start
//                  a line of its own. depthcued logs through it.
//   a rate         peer_log() logs lines that a peer's traffic causes (connects,
//                  refusals, closes) through one token bucket for the process
//                  (default: bursts of 200 lines, 20 a second); lines over it are
//                  counted and their number is logged with the next line let
//                  through.
//
// Thread-safety: thread-safe.
#pragma once

#include <spdlog/formatter.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>

namespace depthcue::device {

/// `text` with control characters and bytes that are not UTF-8 escaped (\n, \r,
/// \t, \\, \xNN); valid multi-byte characters stay.
std::string log_escape(std::string_view text);

/// A spdlog formatter for `pattern` whose %v is the escaped message.
std::unique_ptr<spdlog::formatter> make_escaping_formatter(const std::string& pattern);

/// A token bucket for log lines.
class LogRateLimiter {
 public:
  /// The rate of a limiter: lines a second, and the burst (the bucket's size).
  struct Rate {
    double per_s;
    double burst;
  };
  LogRateLimiter(double per_s, double burst);
  /// Whether one more line may be logged now; *suppressed: the lines refused
  /// since the last one admitted (0 if none), reported once.
  bool admit(std::uint64_t* suppressed);
  /// Sets the rate and fills the bucket.
  void set_rate(double per_s, double burst);
  Rate rate() const;

 private:
  mutable std::mutex mu_;
  double per_s_, burst_, tokens_;
  std::chrono::steady_clock::time_point at_;
  std::uint64_t suppressed_ = 0;
};

/// The process's limiter for peer-caused lines, at kPeerLogRate to begin with.
inline constexpr LogRateLimiter::Rate kPeerLogRate{20, 200};
LogRateLimiter& peer_log_limiter();

/// spdlog::log() through peer_log_limiter().
template <typename... Args>
void peer_log(spdlog::level::level_enum level, spdlog::format_string_t<Args...> fmt, Args&&... args) {
  if (!spdlog::should_log(level)) return;
  std::uint64_t suppressed = 0;
  if (!peer_log_limiter().admit(&suppressed)) return;
  if (suppressed > 0) spdlog::warn("{} log lines caused by peers were suppressed (rate limit)", suppressed);
  spdlog::log(level, fmt, std::forward<Args>(args)...);
}

}  // namespace depthcue::device
