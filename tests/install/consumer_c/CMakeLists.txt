# An integrator's C program, built outside the project against an installed
# depthcue (CMAKE_PREFIX_PATH=PREFIX), in a project with no C++ enabled: the
# install test (tests/install) builds it, and builds consumer.c once more with
# pkg-config (depthcue-host-c.pc).
cmake_minimum_required(VERSION 3.22)
project(depthcue_consumer_c LANGUAGES C)
find_package(depthcue ${EXPECTED_VERSION} EXACT CONFIG REQUIRED)
add_executable(consumer_c consumer.c)
set_target_properties(consumer_c PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
target_compile_options(consumer_c PRIVATE -Wall -Wextra -Wpedantic -Werror)
target_link_libraries(consumer_c PRIVATE depthcue::host_c)
