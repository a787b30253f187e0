# Programs: every one may use any library of proto/, sdk/, cuda/, device/ and host/.
# Libraries that other tools share come first.
depthcue_add_subdirectories(
  eval)      # depthcue_eval_lib (also used by sgm_rejections)
