// depthcue Python bindings: what the binding's translation units share.
//
// The binding is thin: every call goes to the C++ host SDK (depthcue/host/device.h)
// or the depth-cue pipeline (depthcue/backends.h); nothing of the protocol is done
// here. A failed call's depthcue::Status is thrown as depthcue::Error and turned
// into the Python exception of its code (depthcue._errors) in one place
// (module.cpp). Blocking calls release the GIL; no SDK thread ever takes it (SDK
// callbacks only fill C++ queues that Python reads), so no SDK thread can wait on
// Python and a Device can be destroyed from any Python thread.
#pragma once

#include <pybind11/pybind11.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>

#include "depthcue/status.h"

namespace depthcue::python {

namespace py = pybind11;

/// Throws depthcue::Error (raised as the Python exception of its code) unless ok.
inline void check(const Status& s) {
  if (!s.is_ok()) throw Error(s);
}
[[noreturn]] inline void fail(StatusCode code, const std::string& message) { throw Error(code, message); }

/// A duration given in seconds as Python passes it; negative, NaN or above a day
/// is kInvalidArgument naming `what`.
std::chrono::milliseconds to_ms(double seconds, const char* what);

/// The interpreter's end. Python 3.11 ends a thread that takes the GIL back once
/// it has begun to finalize, by unwinding it from inside the GIL's acquisition;
/// from inside a destructor (a GIL guard's) that aborts the whole process. So the
/// binding's atexit handler (device.cpp) sets `exiting`, closes every Device,
/// and, with the GIL released, waits until no thread is inside a NoGil section:
/// every waiting thread takes the GIL back while Python still runs. From then on
/// NoGil keeps the GIL and waits poll once, so no thread leaves it again.
struct ExitState {
  std::atomic<bool> exiting{false};
  std::atomic<int> inside{0};  ///< threads between a NoGil's release and its re-acquisition
};
inline ExitState g_exit;

/// Releases the GIL for its scope, like py::gil_scoped_release, except once the
/// interpreter is ending (above): then it keeps it. A thread that would still
/// take the GIL back during finalization (one busy past the atexit handler's
/// wait) stays parked instead, touching nothing, until the process exits.
class NoGil {
 public:
  NoGil() {
    ++g_exit.inside;  // before the check: the atexit handler sets `exiting`, then waits for 0
    if (g_exit.exiting.load()) {
      --g_exit.inside;
      return;
    }
    state_ = PyEval_SaveThread();
  }
  ~NoGil() {
    if (!state_) return;
    if (finalizing())
      for (;;) std::this_thread::sleep_for(std::chrono::hours(24));
    PyEval_RestoreThread(state_);
    --g_exit.inside;
  }
  NoGil(const NoGil&) = delete;
  NoGil& operator=(const NoGil&) = delete;

 private:
  static bool finalizing() {
#if PY_VERSION_HEX >= 0x030D0000
    return Py_IsFinalizing() != 0;
#else
    return _Py_IsFinalizing() != 0;
#endif
  }
  PyThreadState* state_ = nullptr;
};

/// Runs `f` without the GIL while waiting slices of at most 100 ms, checking for
/// signals (Ctrl-C) between them: `f(slice)` returns true when it is done.
/// Returns false when `total` (negative: forever) passed first, and, once the
/// interpreter is ending, after one poll.
template <typename F>
bool wait_in_slices(std::chrono::milliseconds total, F&& f) {
  using Clock = std::chrono::steady_clock;
  const bool forever = total.count() < 0;
  const auto deadline = Clock::now() + (forever ? std::chrono::milliseconds(0) : total);
  for (;;) {
    std::chrono::milliseconds slice(100);
    if (!forever) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() <= 0) slice = std::chrono::milliseconds(0);
      else if (left < slice) slice = left;
    }
    if (g_exit.exiting.load()) return f(std::chrono::milliseconds(0));
    bool done;
    {
      NoGil nogil;
      done = f(slice);
    }
    if (done) return true;
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    if (!forever && Clock::now() >= deadline) return false;
  }
}

void bind_types(py::module_& m);
void bind_device(py::module_& m);
void bind_render(py::module_& m);

}  // namespace depthcue::python
