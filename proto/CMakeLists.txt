# The control protocol's schema (depthcue.v1), compiled to depthcue_proto.
depthcue_add_subdirectories(depthcue)
