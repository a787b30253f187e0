#include "depthcue/capture/frame_source.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>

#include "depthcue/capture/test_pattern_source.h"

namespace depthcue::capture {

std::int64_t unix_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

Status parse_source_spec(const std::string& text, SourceSpec* out) {
  if (text.empty()) return {StatusCode::kInvalidArgument, "source is empty (expected e.g. synthetic, replay:DIR)"};
  const auto colon = text.find(':');
  SourceSpec s;
  s.kind = text.substr(0, colon);
  if (colon != std::string::npos) s.argument = text.substr(colon + 1);
  if (s.kind.empty()) return {StatusCode::kInvalidArgument, "source '" + text + "' has no kind before ':'"};
  *out = s;
  return Status::ok();
}

FrameSourceRegistry& FrameSourceRegistry::instance() {
  static FrameSourceRegistry registry;
  return registry;
}

FrameSourceRegistry::FrameSourceRegistry() {
  // The test pattern lives in this library, so it is always there.
  entries_.push_back(
      {"test-pattern",
       "test-pattern[:hang-after=N]  a tiny moving pattern with exact disparity (a test source); hang-after: next() "
       "hangs after N frames, as a driver that never returns (tests of the service watchdog)",
       [](const std::string& arg, const SourceOptions& o, Status* st) -> std::unique_ptr<FrameSource> {
         TestPatternConfig c;
         if (!arg.empty()) {
           const std::string key = "hang-after=";
           char* end = nullptr;
           const char* digits = arg.c_str() + key.size();
           const unsigned long long n =
               arg.compare(0, key.size(), key) == 0 && *digits >= '0' && *digits <= '9' ? std::strtoull(digits, &end, 10) : 0;
           if (!end || *end != '\0' || n > 1000000000ull) {
             *st = {StatusCode::kInvalidArgument,
                    "test-pattern: '" + arg + "' is not hang-after=N with N a number of frames in [0, 1e9]"};
             return nullptr;
           }
           c.hang_after_frames = static_cast<std::int64_t>(n);
         }
         c.width = o.width;
         c.height = o.height;
         c.fps = o.fps;
         c.still = o.still;
         try {
           auto s = std::make_unique<TestPatternSource>(c);
           *st = Status::ok();
           return s;
         } catch (const Error& e) {
           *st = e.status();
           return nullptr;
         }
       }});
}

void FrameSourceRegistry::add(const std::string& kind, const std::string& usage, FrameSourceFactory factory) {
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& e : entries_) {
    if (e.kind == kind) {
      e.usage = usage;
      e.factory = std::move(factory);
      return;
    }
  }
  entries_.push_back({kind, usage, std::move(factory)});
}

std::unique_ptr<FrameSource> FrameSourceRegistry::create(const std::string& text, const SourceOptions& options,
                                                         Status* status) const {
  SourceSpec spec;
  *status = parse_source_spec(text, &spec);
  if (!status->is_ok()) return nullptr;
  FrameSourceFactory factory;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& e : entries_)
      if (e.kind == spec.kind) factory = e.factory;
  }
  if (!factory) {
    std::string known;
    for (const auto& k : kinds()) known += (known.empty() ? "" : ", ") + k;
    *status = {StatusCode::kNotFound, "source '" + spec.kind + "' is not in this build (known: " + known + ")"};
    return nullptr;
  }
  return factory(spec.argument, options, status);
}

std::vector<std::string> FrameSourceRegistry::kinds() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::string> k;
  for (const auto& e : entries_) k.push_back(e.kind);
  std::sort(k.begin(), k.end());
  return k;
}

std::vector<std::string> FrameSourceRegistry::usages() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::string> u;
  for (const auto& e : entries_) u.push_back(e.usage);
  std::sort(u.begin(), u.end());
  return u;
}

}  // namespace depthcue::capture
