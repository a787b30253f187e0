// Bounded loops for the loopback tests: each waits for frames or a state with a
// deadline, so a test ends by itself whatever the backend does.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <thread>

#include "depthcue/capture/aravis/aravis_source.h"

namespace depthcue::capture::testing_util {

using std::chrono::milliseconds;
using std::chrono::seconds;
using TestClock = std::chrono::steady_clock;

inline std::int64_t mono_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(TestClock::now().time_since_epoch()).count();
}

/// Calls `on_frame` for every stereo frame until it returns false or `limit`
/// passes; returns how many frames were seen. Losses (kUnavailable) are waited
/// out; other errors fail the test.
inline int collect(AravisStereoSource& source, std::chrono::steady_clock::duration limit,
                   const std::function<bool(const AravisStereoFrame&)>& on_frame) {
  const auto deadline = TestClock::now() + limit;
  AravisStereoFrame frame;
  int n = 0;
  while (TestClock::now() < deadline) {
    const Status st = source.next_frame(&frame, milliseconds(200));
    if (st.is_ok()) {
      ++n;
      if (!on_frame(frame)) break;
    } else if (st.code() == StatusCode::kUnavailable) {
      std::this_thread::sleep_for(milliseconds(50));
    } else if (st.code() != StatusCode::kTimeout) {
      ADD_FAILURE() << st.to_string();
      break;
    }
  }
  return n;
}

/// Waits until `pred` holds or `limit` passes; returns whether it held.
inline bool wait_for(std::chrono::steady_clock::duration limit, const std::function<bool()>& pred) {
  const auto deadline = TestClock::now() + limit;
  while (TestClock::now() < deadline) {
    if (pred()) return true;
    std::this_thread::sleep_for(milliseconds(20));
  }
  return pred();
}

inline std::unique_ptr<AravisStereoSource> make_source(const AravisConfig& c) {
  Status st;
  auto s = AravisStereoSource::create(c, &st);
  EXPECT_TRUE(s && st.is_ok()) << st.to_string();
  return s;
}

}  // namespace depthcue::capture::testing_util
