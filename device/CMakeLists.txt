# The device service. Folders in dependency order: each uses only the ones before
# it (and proto/, sdk/, cuda/).
depthcue_add_subdirectories(
  sim        # depthcue_sim: the synthetic stereo camera
  capture    # depthcue_capture, the capture backends, depthcue_frame_sources
  usb        # depthcue_usb_device: the FunctionFS side of the USB transport
  backends   # depthcue_stereo_all, depthcue_pipeline_all: every backend of this build
  service    # depthcue_device: the service as a library
  web        # depthcue_web: the set-up page (an HTTP client of the service through the host SDK)
  daemon     # depthcued
  systemd)   # its units, udev rules and maintainer scripts (no targets)
