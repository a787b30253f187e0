# An integrator's C++ program, built outside the project against an installed
# depthcue (CMAKE_PREFIX_PATH=PREFIX): the install test (tests/install) builds it.
cmake_minimum_required(VERSION 3.22)
project(depthcue_consumer_cpp LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
# EXPECTED_VERSION: the version the installed tree must be (the build's).
find_package(depthcue ${EXPECTED_VERSION} EXACT CONFIG REQUIRED)
add_executable(consumer_cpp consumer.cpp)
target_link_libraries(consumer_cpp PRIVATE depthcue::host depthcue::core)
target_compile_options(consumer_cpp PRIVATE -Wall -Wextra -Werror)
target_compile_definitions(consumer_cpp PRIVATE DEPTHCUE_PACKAGE_VERSION="${depthcue_VERSION}")
