# Each component owns a child folder with its own CMakeLists.txt.
depthcue_add_subdirectories()
