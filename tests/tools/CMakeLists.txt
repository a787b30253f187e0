# End-to-end tests of the tools through their real executables.
if(TARGET depthcue-render)
  depthcue_add_gtest(depthcue_render_tests
    SOURCES test_render.cpp
    LIBS depthcue_sdk_cv depthcue_backends)
  if(TARGET depthcue_render_tests)
    target_compile_definitions(depthcue_render_tests PRIVATE
      DEPTHCUE_RENDER_EXE="$<TARGET_FILE:depthcue-render>")
    add_dependencies(depthcue_render_tests depthcue-render)
  endif()
endif()
