# Shards of the long test programs when DEPTHCUE_TEST_SHARDS is on (the sanitizer
# presets; cmake/DepthcueOptions.cmake): about 40 s of the slower sanitizer's time a
# shard, from the per-case costs of the full asan and tsan runs before the shards
# (the shards' own are in tools/ctest-costs), and never more shards than cases.
# Every other program is one shard; -DDEPTHCUE_TEST_SHARDS_<program>=N overrides.
foreach(_entry device:18 host:8 gst:8 ctl:8 capture_aravis_loopback:6 daemon:4 frame_loop:3 auth:3 stereo:3
               render:3 capture_aravis_service:2 capture_aravis_unit:2 sim:2 sdk:2 focus_track:2
               pipeline_config_service:2 protocol:2 sim_unrectified:2 ctl_calibrate:2)
  string(REPLACE ":" ";" _entry "${_entry}")
  list(GET _entry 0 _program)
  list(GET _entry 1 _shards)
  if(NOT DEFINED DEPTHCUE_TEST_SHARDS_depthcue_${_program}_tests)
    set(DEPTHCUE_TEST_SHARDS_depthcue_${_program}_tests ${_shards})
  endif()
endforeach()

# Each test folder has its own CMakeLists.txt; none uses another's targets, so their
# order does not matter.
depthcue_add_subdirectories()

# depthcue_tests: every GoogleTest executable (and, through their dependencies, the
# programs they start); depthcue_tests_<label>: those of one CTest label. A build
# that is only there to run tests (the asan and tsan presets) builds these instead
# of everything.
get_property(_depthcue_tests GLOBAL PROPERTY DEPTHCUE_TEST_EXECUTABLES)
add_custom_target(depthcue_tests)
if(_depthcue_tests)
  add_dependencies(depthcue_tests ${_depthcue_tests})
endif()
get_property(_depthcue_test_labels GLOBAL PROPERTY DEPTHCUE_TEST_LABELS)
if(_depthcue_test_labels)
  list(REMOVE_DUPLICATES _depthcue_test_labels)
endif()
foreach(label ${_depthcue_test_labels})
  get_property(_depthcue_label_tests GLOBAL PROPERTY DEPTHCUE_TEST_EXECUTABLES_${label})
  add_custom_target(depthcue_tests_${label})
  add_dependencies(depthcue_tests_${label} ${_depthcue_label_tests})
endforeach()

# depthcue_tests_unit_integration: the unit and integration tests, what CI runs
# under ASan + UBSan (the test preset asan-ci): every test executable but those of
# the labels below, the end-to-end tests of programs (ctl, gst, soak), those of a
# machine CI does not have (vm, gpu), and those with a build of their own (fuzz,
# python). A test of one of these labels that another test program also needs is
# still built through that program's dependencies.
set(_depthcue_not_unit_integration ctl gst soak vm gpu fuzz python)
set(_depthcue_left_out "")
foreach(label ${_depthcue_not_unit_integration})
  get_property(_depthcue_label_tests GLOBAL PROPERTY DEPTHCUE_TEST_EXECUTABLES_${label})
  list(APPEND _depthcue_left_out ${_depthcue_label_tests})
endforeach()
set(_depthcue_unit_integration ${_depthcue_tests})
if(_depthcue_left_out)
  list(REMOVE_ITEM _depthcue_unit_integration ${_depthcue_left_out})
endif()
add_custom_target(depthcue_tests_unit_integration)
if(_depthcue_unit_integration)
  add_dependencies(depthcue_tests_unit_integration ${_depthcue_unit_integration})
endif()
# The programs the scripted tests start (web.*: depthcued and depthcue-ctl), which no
# test program of the set might otherwise need.
foreach(program depthcued depthcue-ctl)
  if(TARGET ${program})
    add_dependencies(depthcue_tests_unit_integration ${program})
  endif()
endforeach()
