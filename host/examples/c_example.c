/* depthcue C ABI example: connect, set focus, take a few frames.
 *   depthcue-c-example [tcp://HOST:PORT] */
#include <stdio.h>

#include "depthcue/host/depthcue_c.h"

int main(int argc, char** argv) {
  const char* uri = argc > 1 ? argv[1] : "tcp://127.0.0.1:7530";
  depthcue_device* dev = NULL;
  depthcue_subscription* sub = NULL;
  depthcue_frame f;
  char text[256];
  int i;
  if (depthcue_connect(uri, &dev) != DEPTHCUE_OK) {
    fprintf(stderr, "depthcue-c-example: %s\n", depthcue_last_error());
    return 1;
  }
  if (depthcue_set_focus_distance_m(dev, 3.0f) != DEPTHCUE_OK) fprintf(stderr, "focus: %s\n", depthcue_last_error());
  if (depthcue_get(dev, "focus.distance_m", text, sizeof text, NULL) == DEPTHCUE_OK) printf("focus.distance_m = %s\n", text);
  if (depthcue_subscribe(dev, DEPTHCUE_STREAM_ENHANCED, DEPTHCUE_CODEC_RAW, 0.0f, 4, &sub) != DEPTHCUE_OK) {
    fprintf(stderr, "subscribe: %s\n", depthcue_last_error());
    depthcue_disconnect(dev);
    return 1;
  }
  for (i = 0; i < 5; ++i) {
    if (depthcue_next_frame(sub, 5000, &f) != DEPTHCUE_OK) {
      fprintf(stderr, "frame: %s\n", depthcue_last_error());
      break;
    }
    printf("frame %llu: %dx%d, %zu bytes, generation %llu\n", (unsigned long long)f.output_sequence, f.width, f.height,
           f.size, (unsigned long long)f.config_generation);
  }
  depthcue_unsubscribe(sub);
  depthcue_disconnect(dev);
  return i == 5 ? 0 : 1;
}
