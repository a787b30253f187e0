/* The C ABI's events and picture-watch limits, used from C (compiled as C99). The
 * device is the default test service: a still test pattern, i.e. a camera whose
 * picture never changes, which the SDK reports as FROZEN. */
#include <pthread.h>
#include <stdio.h>
#include <string.h>

#include "depthcue/host/depthcue_c.h"

struct event_log {
  pthread_mutex_t mu;
  int frozen_raised;
  uint32_t frozen_subscription;
  int frozen_stream;
  char description[256];
};

static void on_event(const depthcue_event* e, void* user) {
  struct event_log* log = (struct event_log*)user;
  pthread_mutex_lock(&log->mu);
  if (e->kind == DEPTHCUE_EVENT_FROZEN && e->raised && log->frozen_raised == 0) {
    log->frozen_subscription = e->subscription_id;
    log->frozen_stream = e->stream;
    snprintf(log->description, sizeof log->description, "%s", e->description);
  }
  if (e->kind == DEPTHCUE_EVENT_FROZEN && e->raised) log->frozen_raised++;
  pthread_mutex_unlock(&log->mu);
}

static int frozen_count(struct event_log* log) {
  int n;
  pthread_mutex_lock(&log->mu);
  n = log->frozen_raised;
  pthread_mutex_unlock(&log->mu);
  return n;
}

/* Returns 0 on success, or the number of the failed check. Writes the reason to why. */
int depthcue_c_api_events_test(const char* uri, char* why, size_t why_len) {
  depthcue_device* dev = NULL;
  depthcue_subscription* sub = NULL;
  depthcue_frame f;
  struct event_log log;
  int i;
  memset(&log, 0, sizeof log);
  pthread_mutex_init(&log.mu, NULL);
#define CHECK(n, cond)                                                              \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      snprintf(why, why_len, "check %d (%s): %s", n, #cond, depthcue_last_error()); \
      if (sub) depthcue_unsubscribe(sub);                                           \
      if (dev) depthcue_disconnect(dev);                                            \
      pthread_mutex_destroy(&log.mu);                                               \
      return n;                                                                     \
    }                                                                               \
  } while (0)

  CHECK(1, depthcue_set_event_callback(NULL, on_event, &log) == DEPTHCUE_INVALID_ARGUMENT);
  CHECK(2, depthcue_connect(uri, &dev) == DEPTHCUE_OK && dev != NULL);
  CHECK(3, depthcue_set_event_callback(dev, on_event, &log) == DEPTHCUE_OK);
  /* A bad limit is refused naming the field, and changes nothing. */
  CHECK(4, depthcue_set_picture_watch(dev, 1, -1, -1, -1) == DEPTHCUE_INVALID_ARGUMENT);
  CHECK(5, strstr(depthcue_last_error(), "frozen_frames") != NULL);
  /* Frozen after 3 frames of one picture, whatever their span; no late or stall
   * checks (not what this test is about, on a busy machine). */
  CHECK(6, depthcue_set_picture_watch(dev, 3, 0, 0, 0) == DEPTHCUE_OK);
  CHECK(7, depthcue_subscribe(dev, DEPTHCUE_STREAM_ENHANCED, DEPTHCUE_CODEC_RAW, 0.0f, 4, &sub) == DEPTHCUE_OK);
  CHECK(8, depthcue_subscription_id(sub) > 0);
  for (i = 0; i < 2000 && frozen_count(&log) == 0; ++i) {
    CHECK(9, depthcue_next_frame(sub, 10000, &f) == DEPTHCUE_OK);
    CHECK(10, f.content_hash != 0);
    CHECK(11, f.plain == 0 ? f.plain_reason == DEPTHCUE_PLAIN_NONE : f.plain_reason != DEPTHCUE_PLAIN_NONE);
    CHECK(12, f.age_ms > -1000.0 && f.age_ms < 60000.0);
  }
  /* The event is delivered on its own thread: give it a moment after the frame that raised it. */
  for (i = 0; i < 1000 && frozen_count(&log) == 0; ++i) depthcue_next_frame(sub, 10, &f);
  CHECK(13, frozen_count(&log) == 1);
  pthread_mutex_lock(&log.mu);
  i = log.frozen_subscription == depthcue_subscription_id(sub) && log.frozen_stream == DEPTHCUE_STREAM_ENHANCED &&
      strstr(log.description, "frozen") != NULL;
  pthread_mutex_unlock(&log.mu);
  CHECK(14, i);
  CHECK(15, depthcue_set_event_callback(dev, NULL, NULL) == DEPTHCUE_OK);
  depthcue_unsubscribe(sub);
  sub = NULL;
  depthcue_disconnect(dev);
  dev = NULL;
  pthread_mutex_destroy(&log.mu);
  return 0;
#undef CHECK
}
