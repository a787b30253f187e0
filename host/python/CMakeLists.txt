# host/python: the Python package `depthcue`, bindings of the host SDK (pybind11
# from Debian; docs/SDK.md, "Python"). The build lays the package out under
# BUILD/python/depthcue (the extension module _depthcue and the package's Python
# files), so PYTHONPATH=BUILD/python imports it; install() puts the same files
# under DEPTHCUE_PYTHON_INSTALL_DIR (component python).
set(DEPTHCUE_PYTHON "AUTO" CACHE STRING "Build the Python bindings: AUTO (if Python, pybind11 and numpy are found), ON, OFF")
set(DEPTHCUE_PYTHON_INSTALL_DIR "lib/python3/dist-packages" CACHE STRING
    "Where install() puts the package depthcue, relative to CMAKE_INSTALL_PREFIX (Debian's layout for /usr)")
if(DEPTHCUE_PYTHON STREQUAL "OFF")
  return()
endif()
macro(depthcue_python_skip why)
  if(DEPTHCUE_PYTHON STREQUAL "ON")
    message(FATAL_ERROR "depthcue: DEPTHCUE_PYTHON=ON but ${why}")
  endif()
  message(STATUS "depthcue: skipping host/python (${why})")
  return()
endmacro()

if(NOT TARGET depthcue_host)
  depthcue_python_skip("no host SDK: protobuf not found")
endif()
# Debian's interpreter, for which python3-numpy and python3-pytest are installed
# (a pyenv or virtualenv python earlier in PATH may have neither);
# -DPython3_EXECUTABLE=... chooses another.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
if(NOT Python3_FOUND)
  depthcue_python_skip("no Python 3 with its headers (python3-dev)")
endif()
find_package(pybind11 CONFIG QUIET)
if(NOT pybind11_FOUND)
  depthcue_python_skip("pybind11 not found (pybind11-dev)")
endif()
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy" RESULT_VARIABLE numpy_rc OUTPUT_QUIET ERROR_QUIET)
if(NOT numpy_rc EQUAL 0)
  depthcue_python_skip("numpy not found for ${Python3_EXECUTABLE} (python3-numpy)")
endif()

set(pkg_dir ${PROJECT_BINARY_DIR}/python/depthcue)
# NO_EXTRAS: no link-time optimisation of the module (a long link on the build
# machines for a wrapper whose work is in the SDK) and no stripping.
pybind11_add_module(depthcue_python MODULE NO_EXTRAS
  src/module.cpp
  src/types.cpp
  src/device.cpp
  src/render.cpp)
set_target_properties(depthcue_python PROPERTIES OUTPUT_NAME _depthcue LIBRARY_OUTPUT_DIRECTORY ${pkg_dir})
# Every pipeline backend this build has (device/backends: the CPU one, and CUDA's
# where built), for render(backend=...).
# The protocol comes with the host SDK (libdepthcue_host.so carries it; a second
# copy in the module would register the schema twice in a process that also loads
# the GStreamer plugin or the C ABI).
target_link_libraries(depthcue_python PRIVATE depthcue_host depthcue_pipeline_all depthcue_warnings depthcue_opt)
set(pkg_files __init__.py _errors.py _depthcue.pyi py.typed)
foreach(f ${pkg_files})
  configure_file(depthcue/${f} ${pkg_dir}/${f} COPYONLY)
endforeach()
list(TRANSFORM pkg_files PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/depthcue/)
install(TARGETS depthcue_python LIBRARY DESTINATION ${DEPTHCUE_PYTHON_INSTALL_DIR}/depthcue COMPONENT python)
depthcue_install_rpath(depthcue_python ${DEPTHCUE_PYTHON_INSTALL_DIR}/depthcue)
install(FILES ${pkg_files} DESTINATION ${DEPTHCUE_PYTHON_INSTALL_DIR}/depthcue COMPONENT python)

# The pytest suite (host/python/tests) against a real depthcued on loopback, the
# example, and an install into a temporary prefix.
if(DEPTHCUE_TESTS)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest" RESULT_VARIABLE pytest_rc OUTPUT_QUIET ERROR_QUIET)
  if(NOT pytest_rc EQUAL 0)
    message(STATUS "depthcue: no python.pytest test (pytest not found for ${Python3_EXECUTABLE}: python3-pytest)")
    return()
  endif()
  add_test(NAME python.pytest
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -rs -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set(env "PYTHONPATH=${PROJECT_BINARY_DIR}/python" "DEPTHCUE_BUILD_DIR=${PROJECT_BINARY_DIR}"
          "DEPTHCUE_CMAKE=${CMAKE_COMMAND}" "DEPTHCUE_PYTHON_INSTALL_DIR=${DEPTHCUE_PYTHON_INSTALL_DIR}")
  # depthcued (device/, configured before) and depthcue-ctl (tools/, after):
  # the tests that need one skip where the build has none.
  if(TARGET depthcued)
    list(APPEND env "DEPTHCUED=$<TARGET_FILE:depthcued>")
  endif()
  list(APPEND env "DEPTHCUE_CTL=$<$<TARGET_EXISTS:depthcue-ctl>:$<TARGET_FILE:depthcue-ctl>>")
  set_tests_properties(python.pytest PROPERTIES ENVIRONMENT "${env}" LABELS python TIMEOUT 900)
endif()
