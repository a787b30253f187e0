# Cross build for aarch64 Linux (a Jetson, or any arm64 board) on an x86-64 Debian 12
# machine, with Debian's cross compilers (crossbuild-essential-arm64) and the target's
# libraries as arm64 multiarch packages (libprotobuf-dev:arm64, ...): the target's root
# is this machine's own /, its libraries in /usr/lib/aarch64-linux-gnu.
# tools/cross-arm64.sh installs what it needs; the preset `arm64` uses this file.
#
# Programs that run during the build (protoc) are this machine's own; the target's
# programs (the tests, CTest's test discovery) run through qemu-user, named by
# CMAKE_CROSSCOMPILING_EMULATOR, so binfmt_misc is not needed.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

set(DEPTHCUE_CROSS_TRIPLET aarch64-linux-gnu)
set(CMAKE_C_COMPILER ${DEPTHCUE_CROSS_TRIPLET}-gcc)
set(CMAKE_CXX_COMPILER ${DEPTHCUE_CROSS_TRIPLET}-g++)
# GCC's note that the passing of some aggregates changed in GCC 10.1 (-Wpsabi) concerns
# mixing objects of older compilers; every object and library here is GCC 12's.
set(CMAKE_CXX_FLAGS_INIT "-Wno-psabi")

# Multiarch: find_library and find_package look in <prefix>/lib/aarch64-linux-gnu, never
# in the host's x86_64-linux-gnu folders.
set(CMAKE_LIBRARY_ARCHITECTURE ${DEPTHCUE_CROSS_TRIPLET})

# No CMAKE_FIND_ROOT_PATH: on Debian the target's root is /, headers are shared between
# architectures (/usr/include) and CMAKE_LIBRARY_ARCHITECTURE picks the library folders.
# The host's own library folders are ignored outright, so that a library or CMake package
# of the build machine (an amd64-only -dev package) is never taken for the target's.
list(APPEND CMAKE_IGNORE_PATH /usr/lib/x86_64-linux-gnu /lib/x86_64-linux-gnu
            /usr/lib/x86_64-linux-gnu/cmake /usr/lib/x86_64-linux-gnu/pkgconfig)

# pkg-config: the target's .pc files only (an amd64 one would make a component that
# then fails to link). Set in the environment, which pkg_check_modules passes on.
set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/${DEPTHCUE_CROSS_TRIPLET}/pkgconfig:/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_PATH} "")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "")

# protoc runs on the build machine: the amd64 protobuf-compiler, of the same version as
# libprotobuf-dev:arm64 (Debian's Multi-Arch: same keeps the two in step).
find_program(DEPTHCUE_HOST_PROTOC protoc PATHS /usr/bin NO_DEFAULT_PATH)
if(DEPTHCUE_HOST_PROTOC)
  set(Protobuf_PROTOC_EXECUTABLE ${DEPTHCUE_HOST_PROTOC} CACHE FILEPATH "protoc of the build machine")
endif()

# qemu-user runs the target's programs with the multiarch root / as the target's (-L /,
# which also overrides a QEMU_LD_PREFIX in the environment): the dynamic loader, libc,
# libstdc++ and libgomp of the arm64 packages (libc6:arm64, libgomp1:arm64, ...), the
# same files an arm64 Debian system has. Not -L /usr/aarch64-linux-gnu: the cross
# toolchain's libc there is an older build than libc6:arm64 (2.36-8cross1 against
# 2.36-9+deb12u15 on Debian 12), its loader would take libc.so.6 from / all the same, and
# the mix hangs the first thread a program starts.
find_program(DEPTHCUE_QEMU_AARCH64 NAMES qemu-aarch64 qemu-aarch64-static)
if(DEPTHCUE_QEMU_AARCH64 AND NOT DEFINED CMAKE_CROSSCOMPILING_EMULATOR)
  set(CMAKE_CROSSCOMPILING_EMULATOR "${DEPTHCUE_QEMU_AARCH64};-L;/"
      CACHE STRING "How the target's programs run on the build machine (qemu-user)")
endif()
