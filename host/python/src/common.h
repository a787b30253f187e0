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

/// Releases the GIL for its scope, like py::gil_scoped_release, except at the
/// interpreter's end: a thread (a daemon thread blocked in a wait) that would take
/// the GIL back while Python finalizes would be ended by Python inside this
/// destructor, which aborts the process; such a thread stays parked here instead,
/// touching nothing, until the process exits.
class NoGil {
 public:
  NoGil() : state_(PyEval_SaveThread()) {}
  ~NoGil() {
    if (finalizing())
      for (;;) std::this_thread::sleep_for(std::chrono::hours(24));
    PyEval_RestoreThread(state_);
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
  PyThreadState* state_;
};

/// Runs `f` without the GIL while waiting slices of at most 100 ms, checking for
/// signals (Ctrl-C) between them: `f(slice)` returns true when it is done.
/// Returns false when `total` (negative: forever) passed first.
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
