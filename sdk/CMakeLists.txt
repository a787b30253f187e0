# The core both sides link. core/ is free of OpenCV and protobuf (it builds on the
# GPU machine). Folders in dependency order: each uses only the ones before it (and
# proto/); none uses cuda/, device/ or host/.
depthcue_add_subdirectories(
  core       # depthcue_sdk (+ depthcue_sdk_cv): images, Params, the CPU reference, file I/O
  stereo     # depthcue_stereo (+ depthcue_stereo_cv): calibration, rectification, SGM reference
  calib      # depthcue_calib: stereo calibration in the field from chessboard views (OpenCV)
  codec      # depthcue_codec: JPEG
  usb        # depthcue_usb_wire: the USB transport's wire contract
  protocol   # depthcue_protocol: framing, transports, the domain types, the adapter
  backends)  # depthcue_backends: make_pipeline and the registry pipeline backends join
