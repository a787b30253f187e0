# The host SDK. Folders in dependency order: each uses only the ones before it (and
# proto/, sdk/); integrator surfaces (examples, bindings, plugins) come after the SDK.
depthcue_add_subdirectories(
  usb        # depthcue_usb_uri, depthcue_usb_host: the libusb side of the USB transport
  sdk        # depthcue_host, depthcue_host_c
  python     # the Python package depthcue: pybind11 bindings of depthcue_host
  gst)       # the GStreamer plugin libgstdepthcue.so (depthcuesrc) on depthcue_host
