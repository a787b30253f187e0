# The Debian packages (CPack's DEB generator; docs/PACKAGING.md). One package per
# install component:
#   device    depthcue-device        depthcued, its units, udev rules, the gadget script,
#                                    /etc/default/depthcued; maintainer scripts that make
#                                    the system user and the state folder
#   host      libdepthcue-host       libdepthcue_host.so, libdepthcue_host_c.so, the host's udev rule
#   host-dev  libdepthcue-host-dev   headers, CMake package files, .pc, proto files
#   tools     depthcue-tools         depthcue-ctl, depthcue-render, depthcue-eval, depthcue-camera-bench
#   python    python3-depthcue       the bindings (host/python)
#   gst       gstreamer1.0-depthcue  the GStreamer source element
# A component this build does not have (no Python, no GStreamer) makes no package.
# Run `cpack -G DEB` in the build tree, or tools/package.sh (BUILD/packages/). The
# packages are for the prefix /usr: configure with -DCMAKE_INSTALL_PREFIX=/usr
# (tools/package.sh does), so that libraries land in /usr/lib/<multiarch> without
# a run path and /etc/default/depthcued in /etc.
if(NOT CMAKE_SYSTEM_NAME STREQUAL "Linux")
  return()
endif()
include(GNUInstallDirs)
if(NOT CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  message(STATUS "depthcue: CMAKE_INSTALL_PREFIX is ${CMAKE_INSTALL_PREFIX}: the Debian packages want /usr "
                 "(tools/package.sh configures it)")
endif()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME depthcue)
set(CPACK_PACKAGE_VENDOR depthcue)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(DEPTHCUE_DEB_MAINTAINER "depthcue maintainers <maintainers@depthcue.example.org>"
    CACHE STRING "Maintainer field of the Debian packages")
set(CPACK_PACKAGE_CONTACT "${DEPTHCUE_DEB_MAINTAINER}")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
# Files installed to absolute paths (/etc/default/depthcued) go under the staging
# folder, not onto this machine.
set(CPACK_SET_DESTDIR ON)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # NAME_VERSION-REVISION_ARCH.deb
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
# Dependencies: the shared libraries each package's programs link (dpkg-shlibdeps),
# and the packages of this project they need, at this very version.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_ENABLE_COMPONENT_DEPENDS ON)
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
endif()
# dpkg-shlibdeps finds the project's own libraries where the build put them; which
# package has them is said by the component dependencies below.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS "")
foreach(t depthcue_host depthcue_host_c)
  if(TARGET ${t})
    get_target_property(dir ${t} BINARY_DIR)
    list(APPEND CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS ${dir})
  endif()
endforeach()
list(REMOVE_DUPLICATES CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS)

# Which components this build installs (get_cmake_property lists every COMPONENT
# some install() rule names).
get_cmake_property(installed COMPONENTS)
set(CPACK_COMPONENTS_ALL "")
foreach(c device host host-dev tools python gst)
  if(c IN_LIST installed)
    list(APPEND CPACK_COMPONENTS_ALL ${c})
  endif()
endforeach()

# The version of Debian's python3 the bindings were built for (3.11 on bookworm).
# (find_package(Python3) ran in host/python's scope: its interpreter is in the cache.)
set(python_depends "python3-numpy")
set(python ${Python3_EXECUTABLE})
if(NOT python)
  set(python ${_Python3_EXECUTABLE})  # FindPython3's cache entry
endif()
if("python" IN_LIST CPACK_COMPONENTS_ALL AND python)
  execute_process(COMMAND ${python} -c "import sys; print(sys.version_info[0], sys.version_info[1])"
                  OUTPUT_VARIABLE py OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE py_rc)
  if(py_rc EQUAL 0 AND py MATCHES "^([0-9]+) ([0-9]+)$")
    math(EXPR next_minor "${CMAKE_MATCH_2} + 1")
    set(python_depends "python3 (>= ${CMAKE_MATCH_1}.${CMAKE_MATCH_2}), python3 (<< ${CMAKE_MATCH_1}.${next_minor}), python3-numpy")
  endif()
endif()

# A CUDA build's programs need the CUDA runtime (libcudart), which no Debian
# package has: NVIDIA's repositories (JetPack on a Jetson) call it
# cuda-cudart-MAJOR-MINOR. Empty: no such dependency.
set(cuda_default "")
if(DEPTHCUE_HAVE_CUDA AND CUDAToolkit_VERSION_MAJOR)
  set(cuda_default "cuda-cudart-${CUDAToolkit_VERSION_MAJOR}-${CUDAToolkit_VERSION_MINOR}")
endif()
set(DEPTHCUE_DEB_CUDA_DEPENDS "${cuda_default}" CACHE STRING
    "The package of the CUDA runtime that a CUDA build's depthcue-device, depthcue-tools and python3-depthcue depend on")
set(cuda_depends "")
if(DEPTHCUE_DEB_CUDA_DEPENDS)
  set(cuda_depends ", ${DEPTHCUE_DEB_CUDA_DEPENDS}")
endif()

# Every package's /usr/share/doc/PACKAGE: copyright, changelog.Debian.gz (Debian
# policy 12.5, 12.7), and the lintian overrides of the findings the packages keep
# (each with its reason; docs/PACKAGING.md, "lintian").
set(debian_doc ${PROJECT_BINARY_DIR}/package/deb)
if(DEFINED ENV{SOURCE_DATE_EPOCH})
  set(changelog_date_cmd date -u -R -d "@$ENV{SOURCE_DATE_EPOCH}")
else()
  set(changelog_date_cmd git -C ${PROJECT_SOURCE_DIR} log -1 --format=%aD)
endif()
execute_process(COMMAND ${changelog_date_cmd} OUTPUT_VARIABLE changelog_date OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE date_rc ERROR_QUIET)
if(NOT date_rc EQUAL 0 OR changelog_date STREQUAL "")
  set(changelog_date "Thu, 01 Jan 1970 00:00:00 +0000")
endif()
function(depthcue_debian_docs component package)
  set(out ${debian_doc}/${package})
  file(MAKE_DIRECTORY ${out})
  configure_file(${PROJECT_SOURCE_DIR}/device/systemd/debian/copyright ${out}/copyright COPYONLY)
  file(WRITE ${out}/changelog.Debian
       "${package} (${PROJECT_VERSION}-1) unstable; urgency=medium\n\n"
       "  * Built with CPack from depthcue ${PROJECT_VERSION}; the release notes are\n"
       "    CHANGELOG.md of the sources.\n\n"
       " -- ${DEPTHCUE_DEB_MAINTAINER}  ${changelog_date}\n")
  execute_process(COMMAND gzip -9nf ${out}/changelog.Debian)
  install(FILES ${out}/copyright ${out}/changelog.Debian.gz DESTINATION share/doc/${package} COMPONENT ${component})
  set(overrides ${PROJECT_SOURCE_DIR}/device/systemd/debian/lintian/${package})
  if(EXISTS ${overrides})
    install(FILES ${overrides} DESTINATION share/lintian/overrides COMPONENT ${component})
  endif()
endfunction()

set(dir ${PROJECT_SOURCE_DIR}/device/systemd/debian)
# device
set(CPACK_DEBIAN_DEVICE_PACKAGE_NAME depthcue-device)
set(CPACK_DEBIAN_DEVICE_PACKAGE_SECTION video)
set(CPACK_DEBIAN_DEVICE_PACKAGE_DEPENDS "adduser${cuda_depends}")
set(CPACK_DEBIAN_DEVICE_PACKAGE_CONTROL_EXTRA ${dir}/postinst ${dir}/prerm ${dir}/postrm ${dir}/conffiles)
set(CPACK_COMPONENT_DEVICE_DESCRIPTION
    "depthcue stereo depth-cue camera: the device service
depthcued captures a stereo pair, computes its disparity, renders pictorial
depth cues (depth of field, local contrast, unsharp masking of the depth
buffer, desaturation) and streams the enhanced frames over Ethernet or USB,
under a protobuf control protocol. The package runs it as the hardened systemd
service depthcued.service (Type=notify with a watchdog) under the system user
depthcue, with its configuration in /var/lib/depthcue, and brings the USB
gadget unit and udev rules for the cameras.")
# host
set(CPACK_DEBIAN_HOST_PACKAGE_NAME libdepthcue-host)
set(CPACK_DEBIAN_HOST_PACKAGE_SECTION libs)
# Its shlibs file (dpkg-shlibdeps of other packages: libdepthcue-host (>= VERSION)
# within one soname) and the ldconfig trigger (CPack's own postinst calls ldconfig too).
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS_POLICY ">=")
configure_file(${PROJECT_SOURCE_DIR}/device/systemd/debian/triggers-host ${debian_doc}/host/triggers COPYONLY)
set(CPACK_DEBIAN_HOST_PACKAGE_CONTROL_EXTRA ${debian_doc}/host/triggers)
set(CPACK_COMPONENT_HOST_DESCRIPTION
    "depthcue stereo depth-cue camera: host SDK libraries
The libraries a display integrates to configure a depthcue camera and receive
its frames: libdepthcue_host (C++) and libdepthcue_host_c (a C ABI), with
discovery, reconnection and frame delivery over TCP or USB, and the udev rule
that lets the logged-in user open the camera over USB.")
# host-dev
set(CPACK_DEBIAN_HOST-DEV_PACKAGE_NAME libdepthcue-host-dev)
set(CPACK_DEBIAN_HOST-DEV_PACKAGE_SECTION libdevel)
set(CPACK_COMPONENT_HOST-DEV_DEPENDS host)
set(CPACK_COMPONENT_HOST-DEV_DESCRIPTION
    "depthcue stereo depth-cue camera: host SDK development files
Headers, the CMake package (find_package(depthcue) gives depthcue::host,
depthcue::host_c and depthcue::core), the pkg-config file of the C ABI and the
control protocol's .proto files.")
# tools
set(CPACK_DEBIAN_TOOLS_PACKAGE_NAME depthcue-tools)
set(CPACK_DEBIAN_TOOLS_PACKAGE_SECTION video)
set(CPACK_COMPONENT_TOOLS_DEPENDS host)
if(cuda_depends)
  string(SUBSTRING "${cuda_depends}" 2 -1 CPACK_DEBIAN_TOOLS_PACKAGE_DEPENDS)
endif()
set(CPACK_COMPONENT_TOOLS_DESCRIPTION
    "depthcue stereo depth-cue camera: field and offline tools
depthcue-ctl configures and inspects a camera from a shell (focus, effects,
calibration, credentials, statistics, snapshots and recordings);
depthcue-render renders the depth cues offline, depthcue-eval evaluates the
stereo matchers, depthcue-camera-bench measures a running camera.")
# python
set(CPACK_DEBIAN_PYTHON_PACKAGE_NAME python3-depthcue)
set(CPACK_DEBIAN_PYTHON_PACKAGE_SECTION python)
set(CPACK_DEBIAN_PYTHON_PACKAGE_DEPENDS "${python_depends}${cuda_depends}")
set(CPACK_COMPONENT_PYTHON_DEPENDS host)
set(CPACK_COMPONENT_PYTHON_DESCRIPTION
    "depthcue stereo depth-cue camera: Python bindings
The module depthcue: the host SDK from Python (connect, configure, frames as
numpy arrays) and the offline renderer.")
# gst
set(CPACK_DEBIAN_GST_PACKAGE_NAME gstreamer1.0-depthcue)
set(CPACK_DEBIAN_GST_PACKAGE_SECTION libs)
set(CPACK_COMPONENT_GST_DEPENDS host)
set(CPACK_COMPONENT_GST_DESCRIPTION
    "depthcue stereo depth-cue camera: GStreamer source element
depthcuesrc, a GStreamer source that receives a depthcue camera's frames
through the host SDK.")

foreach(c ${CPACK_COMPONENTS_ALL})
  string(TOUPPER ${c} C)
  depthcue_debian_docs(${c} ${CPACK_DEBIAN_${C}_PACKAGE_NAME})
endforeach()
if("device" IN_LIST CPACK_COMPONENTS_ALL)
  # The unit's Documentation=.
  install(FILES ${PROJECT_SOURCE_DIR}/docs/PACKAGING.md DESTINATION share/doc/depthcue-device COMPONENT device)
endif()

include(CPack)
