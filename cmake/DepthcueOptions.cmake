# Warnings and small helpers shared by every folder.
add_library(depthcue_warnings INTERFACE)
target_compile_options(depthcue_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter>)
if(DEPTHCUE_WERROR)
  target_compile_options(depthcue_warnings INTERFACE $<$<COMPILE_LANGUAGE:CXX>:-Werror>)
endif()

# Portable optimisation only: no -march=native (the device is aarch64, the VM
# tests run on a baseline x86-64 CPU).
add_library(depthcue_opt INTERFACE)
target_compile_options(depthcue_opt INTERFACE
  $<$<AND:$<COMPILE_LANGUAGE:CXX>,$<CONFIG:Release,RelWithDebInfo>>:-O3 -fno-math-errno -fno-trapping-math>)

# depthcue_add_subdirectories([child ...])
# Adds the named child folders in the order given (a folder may use the targets of
# those before it), then every other direct child folder that holds a
# CMakeLists.txt, so that a new component owns its folder without editing its
# parent. The folders added last may use every named one, never each other: their
# order (by name) is nothing to rely on.
function(depthcue_add_subdirectories)
  foreach(child ${ARGN})
    if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${child}/CMakeLists.txt)
      message(FATAL_ERROR "depthcue_add_subdirectories: ${CMAKE_CURRENT_SOURCE_DIR}/${child} has no CMakeLists.txt")
    endif()
    add_subdirectory(${child})
  endforeach()
  file(GLOB children RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
  list(SORT children)
  foreach(child ${children})
    if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${child}
       AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${child}/CMakeLists.txt
       AND NOT child IN_LIST ARGN)
      add_subdirectory(${child})
    endif()
  endforeach()
endfunction()

# How CTest runs a GoogleTest program: one CTest test per gtest case (OFF, the
# default), or the program's cases in a few processes (ON, the sanitizer presets).
# Under ASan or TSan a process costs about 0.4-0.5 s of CPU before its first case
# (relocations, the shadow memory, LeakSanitizer's scan at exit), about 390 s of
# CI's CPU over the asan-ci tests' 784 cases; in shards the cases of one shard run
# one after the other in one process, as they do when the program is run by hand.
option(DEPTHCUE_TEST_SHARDS "Run each GoogleTest program as a few CTest shards instead of one test a case" OFF)

# depthcue_add_gtest(NAME SOURCES... LIBS ... [LABELS ...])
# A GoogleTest executable registered with CTest: one CTest test per gtest case, or
# with DEPTHCUE_TEST_SHARDS on, DEPTHCUE_TEST_SHARDS_<NAME> tests (1 when that is
# unset; tests/CMakeLists.txt sets it for the long programs) named
# NAME.shard-I-of-N, each running the cases gtest gives shard I (GTEST_TOTAL_SHARDS,
# GTEST_SHARD_INDEX). The names of the tests are in ${NAME}_TESTS in the caller's
# scope in shard mode (in per-case mode CTest learns them only from the discovery).
# In shard mode a case is left out by name through GTEST_FILTER (the test presets'
# environment); per case, each test's own --gtest_filter overrides that variable, so
# a per-case preset leaves a case out by CTest's name filter instead (as arm64 does).
# The cases of a shard share one process: a case that leaves a thread running or
# the environment changed meets the next one (a LeakSanitizer report at exit names
# no case), as when the program is run by hand.
function(depthcue_add_gtest name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT DEPTHCUE_HAVE_GTEST)
    return()
  endif()
  # A cross build runs the chosen ones through its emulator (cmake/DepthcueCross.cmake).
  if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR AND name IN_LIST DEPTHCUE_EMULATOR_TESTS)
    list(APPEND T_LABELS qemu)
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main depthcue_warnings)
  # For the aggregate targets of tests/CMakeLists.txt (depthcue_tests, depthcue_tests_<label>):
  # a build that only runs tests (the sanitizer builds) builds only these.
  set_property(GLOBAL APPEND PROPERTY DEPTHCUE_TEST_EXECUTABLES ${name})
  foreach(label ${T_LABELS})
    set_property(GLOBAL APPEND PROPERTY DEPTHCUE_TEST_LABELS ${label})
    set_property(GLOBAL APPEND PROPERTY DEPTHCUE_TEST_EXECUTABLES_${label} ${name})
  endforeach()
  target_compile_definitions(${name} PRIVATE
    DEPTHCUE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DEPTHCUE_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
  if(DEPTHCUE_TEST_SHARDS)
    set(shards 1)
    if(DEFINED DEPTHCUE_TEST_SHARDS_${name})
      set(shards ${DEPTHCUE_TEST_SHARDS_${name}})
    endif()
    if(NOT shards MATCHES "^[1-9][0-9]*$")
      message(FATAL_ERROR "DEPTHCUE_TEST_SHARDS_${name} is '${shards}': expected a count of at least 1")
    endif()
    set(names "")
    math(EXPR last "${shards} - 1")
    foreach(i RANGE ${last})
      math(EXPR shown "${i} + 1")
      set(test ${name}.shard-${shown}-of-${shards})
      # An executable that this build does not make (a build preset of fewer targets)
      # fails as "not found"; its labels leave it out of the test presets that leave
      # out its label, as the per-case placeholder does.
      add_test(NAME ${test} COMMAND ${name})
      set_tests_properties(${test} PROPERTIES
        ENVIRONMENT "GTEST_TOTAL_SHARDS=${shards};GTEST_SHARD_INDEX=${i}")
      if(T_LABELS)
        set_tests_properties(${test} PROPERTIES LABELS "${T_LABELS}")
      endif()
      list(APPEND names ${test})
    endforeach()
    set(${name}_TESTS ${names} PARENT_SCOPE)
    return()
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  if(T_LABELS)
    # The labels are set here, not through gtest_discover_tests' PROPERTIES: that splits
    # a list-valued property into separate arguments (only the first label would stay),
    # and it gives none to the ${name}_NOT_BUILT placeholder that CTest runs (and fails)
    # when the executable is absent. A build preset that builds only some labels' tests
    # (asan-ci, tsan-ci) leaves the others unbuilt, and its test preset leaves out those
    # labels: the placeholder must carry them to be left out too. CTest reads this file
    # after the discovered tests (their names are in ${name}_TESTS: gtest_discover_tests'
    # default TEST_LIST, and its default placeholder name; a TEST_LIST, TEST_PREFIX or
    # TEST_SUFFIX argument above would have to be followed here).
    set(labels_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
    file(WRITE ${labels_file}
         "if(${name}_TESTS)\n"
         "  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${T_LABELS}\")\n"
         "elseif(NOT DEFINED ${name}_TESTS)\n"
         "  set_tests_properties(${name}_NOT_BUILT PROPERTIES LABELS \"${T_LABELS}\")\n"
         "endif()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${labels_file})
  endif()
endfunction()
