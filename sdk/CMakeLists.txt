# The core both sides link. core/ is free of OpenCV and protobuf (it builds on
# the GPU machine); the other folders add their own targets.
depthcue_add_subdirectories()
