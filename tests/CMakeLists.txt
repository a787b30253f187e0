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
