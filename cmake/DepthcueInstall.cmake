# The package files integrators use, installed with the headers (component
# host-dev):
#   LIBDIR/cmake/depthcue/depthcueConfig.cmake, depthcueConfigVersion.cmake,
#     depthcueTargets*.cmake    find_package(depthcue CONFIG): depthcue::host,
#                               depthcue::host_c, depthcue::core (cmake/depthcueConfig.cmake.in)
#   LIBDIR/pkgconfig/depthcue-host-c.pc   the C ABI for pkg-config
# Written only where the host SDK is built (it needs protobuf).
if(NOT TARGET depthcue_host OR NOT TARGET depthcue_host_c)
  message(STATUS "depthcue: no CMake package or pkg-config file (no host SDK in this build)")
  return()
endif()
include(CMakePackageConfigHelpers)

set(DEPTHCUE_CMAKE_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/depthcue)
install(EXPORT depthcueTargets NAMESPACE depthcue:: DESTINATION ${DEPTHCUE_CMAKE_INSTALL_DIR} COMPONENT host-dev)
if(OpenMP_CXX_FOUND)
  set(DEPTHCUE_CORE_OPENMP TRUE)
else()
  set(DEPTHCUE_CORE_OPENMP FALSE)
endif()
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/depthcueConfig.cmake.in
  ${PROJECT_BINARY_DIR}/package/depthcueConfig.cmake INSTALL_DESTINATION ${DEPTHCUE_CMAKE_INSTALL_DIR})
# While the major is 0 every minor may change the ABI (the soname is 0.MINOR): a
# request for 0.1 accepts 0.1.x only; from 1.0 on, the same major.
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(compatibility SameMinorVersion)
else()
  set(compatibility SameMajorVersion)
endif()
write_basic_package_version_file(${PROJECT_BINARY_DIR}/package/depthcueConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY ${compatibility})
install(FILES ${PROJECT_BINARY_DIR}/package/depthcueConfig.cmake ${PROJECT_BINARY_DIR}/package/depthcueConfigVersion.cmake
        DESTINATION ${DEPTHCUE_CMAKE_INSTALL_DIR} COMPONENT host-dev)

file(RELATIVE_PATH DEPTHCUE_PC_TO_PREFIX "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
string(REGEX REPLACE "/$" "" DEPTHCUE_PC_TO_PREFIX "${DEPTHCUE_PC_TO_PREFIX}")
configure_file(${CMAKE_CURRENT_LIST_DIR}/depthcue-host-c.pc.in ${PROJECT_BINARY_DIR}/package/depthcue-host-c.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/package/depthcue-host-c.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig
        COMPONENT host-dev)
