// depthcue Python bindings: the extension module depthcue._depthcue (imported by
// the package depthcue, host/python/depthcue/__init__.py), and the one place
// where a depthcue::Status becomes a Python exception.
#include <pybind11/pybind11.h>

#include <cmath>

#include "common.h"
#include "depthcue/protocol/version.h"
#include "depthcue/version.h"

namespace depthcue::python {

std::chrono::milliseconds to_ms(double seconds, const char* what) {
  if (!(seconds >= 0) || seconds > 86400)
    fail(StatusCode::kInvalidArgument,
         std::string(what) + " = " + std::to_string(seconds) + " s is out of range [0, 86400]");
  return std::chrono::milliseconds(static_cast<long long>(std::llround(seconds * 1000.0)));
}

namespace {

// The class of depthcue._errors that a code is raised as.
const char* error_class(StatusCode c) {
  switch (c) {
    case StatusCode::kInvalidArgument: return "InvalidArgument";
    case StatusCode::kNotFound: return "NotFound";
    case StatusCode::kUnavailable: return "Unavailable";
    case StatusCode::kIoError: return "IoError";
    case StatusCode::kBadFormat: return "BadFormat";
    case StatusCode::kFailedPrecondition: return "FailedPrecondition";
    case StatusCode::kInternal: return "Internal";
    case StatusCode::kTimeout: return "Timeout";
    case StatusCode::kAborted: return "Aborted";
    case StatusCode::kPermissionDenied: return "PermissionDenied";
    case StatusCode::kOk: break;
  }
  return "Error";
}

// depthcue._errors, held from the module's start to the process's end (the
// translator may run until then; a captureless function must reach it).
PyObject* g_errors = nullptr;

}  // namespace
}  // namespace depthcue::python

PYBIND11_MODULE(_depthcue, m) {
  namespace py = pybind11;
  using namespace depthcue::python;
  m.doc() = "The depthcue host SDK (C++) for Python: connect to a depthcue camera, configure it, "
            "receive its frames as numpy arrays, and render the depth cues offline. Import the "
            "package depthcue, not this module.";
  // The exception classes live in Python (several bases each: InvalidArgument is
  // also a ValueError, Timeout a TimeoutError, ...); held for the module's life.
  g_errors = py::module_::import("depthcue._errors").release().ptr();
  py::register_exception_translator([](std::exception_ptr p) {
    if (!p) return;
    try {
      std::rethrow_exception(p);
    } catch (const depthcue::Error& e) {
      py::handle mod(g_errors);
      py::object cls = mod.attr(error_class(e.code()));
      PyErr_SetString(cls.ptr(), e.what());
    }
  });
  // The project version, the same as every program's --version and the SDK's.
  m.attr("__version__") = DEPTHCUE_VERSION_STRING;
  m.attr("PROTOCOL_VERSION") = depthcue::protocol::version_string(depthcue::protocol::kProtocolMajor,
                                                                   depthcue::protocol::kProtocolMinor);
  bind_types(m);
  bind_device(m);
  bind_render(m);
}
