# Where install() puts things (GNUInstallDirs: with prefix /usr on Debian,
# lib/<multiarch>; elsewhere lib), and the run path of installed programs and
# modules that link the project's shared libraries.
include(GNUInstallDirs)

# The shared libraries' soname version (libdepthcue_host.so.DEPTHCUE_SOVERSION):
# 0.MINOR while the major is 0 (every minor may change the ABI), the major after that.
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(DEPTHCUE_SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
else()
  set(DEPTHCUE_SOVERSION ${PROJECT_VERSION_MAJOR})
endif()

# depthcue_install_rpath(TARGET INSTALL_DIR)
# An installed TARGET, put into INSTALL_DIR (relative to the prefix), finds the
# project's shared libraries through $ORIGIN, so a tree installed under any prefix
# (cmake --install --prefix P) runs where it lies. Where the library directory is
# one the linker searches anyway (/usr/lib/<multiarch> of a package build), no run
# path is written.
function(depthcue_install_rpath target install_dir)
  if("${CMAKE_INSTALL_FULL_LIBDIR}" IN_LIST CMAKE_PLATFORM_IMPLICIT_LINK_DIRECTORIES
     OR "${CMAKE_INSTALL_FULL_LIBDIR}" IN_LIST CMAKE_CXX_IMPLICIT_LINK_DIRECTORIES)
    return()
  endif()
  file(RELATIVE_PATH rel "/${install_dir}" "/${CMAKE_INSTALL_LIBDIR}")
  if(rel STREQUAL "")
    set(rel ".")
  endif()
  set_target_properties(${target} PROPERTIES INSTALL_RPATH "$ORIGIN/${rel}")
endfunction()
