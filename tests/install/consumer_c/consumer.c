/* An integrator's C program against an installed depthcue's C ABI
 * (libdepthcue_host_c.so): the library's version, connect, the device's identity,
 * a stream. Exit 0 and one line "consumer_c: ..." on stdout when every check
 * holds; 1 and the failed check on stderr otherwise.
 *
 *   consumer_c URI */
#include <depthcue/host/depthcue_c.h>
#include <depthcue/version.h>

#include <stdio.h>
#include <string.h>

static int fail(const char* what) {
  fprintf(stderr, "consumer_c: %s: %s\n", what, depthcue_last_error());
  return 1;
}

int main(int argc, char** argv) {
  depthcue_device* dev = NULL;
  depthcue_subscription* sub = NULL;
  depthcue_frame frame;
  char info[16384];
  char want[64];
  int frames = 0;
  if (argc != 2) return fail("usage: consumer_c URI");
  /* The header and the library are one version. */
  if (strcmp(depthcue_version(), DEPTHCUE_VERSION_STRING) != 0) return fail("depthcue_version() is not the header's");
  if (depthcue_connect(argv[1], &dev) != DEPTHCUE_OK) return fail("connect");
  if (depthcue_get_info_json(dev, info, sizeof info, NULL) != DEPTHCUE_OK) return fail("info");
  snprintf(want, sizeof want, "\"%s\"", DEPTHCUE_VERSION_STRING);
  if (!strstr(info, want)) return fail("the device's identity does not carry the version");
  if (depthcue_subscribe(dev, DEPTHCUE_STREAM_ENHANCED, DEPTHCUE_CODEC_RAW, 0.0f, 2, &sub) != DEPTHCUE_OK)
    return fail("subscribe");
  for (; frames < 3; ++frames) {
    if (depthcue_next_frame(sub, 10000, &frame) != DEPTHCUE_OK) return fail("next frame");
    if (frame.width <= 0 || frame.size < (size_t)frame.width * 3) return fail("an empty frame");
  }
  printf("consumer_c: version %s, %d frames of %dx%d\n", depthcue_version(), frames, frame.width, frame.height);
  depthcue_unsubscribe(sub);
  depthcue_disconnect(dev);
  return 0;
}
