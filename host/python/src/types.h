// depthcue Python bindings: helpers of types.cpp that the other units use.
#pragma once

#include <string>

#include "common.h"
#include "depthcue/protocol/types.h"

namespace depthcue::python {

/// json.loads(json).
py::object json_to_python(const std::string& json);
/// The assignments of Device.set() and render(): "PATH=VALUE" strs and {PATH:
/// value} dicts, parsed as `depthcue-ctl set` parses them (errors name the path).
protocol::ConfigUpdate parse_assignments(const py::args& assignments);

}  // namespace depthcue::python
