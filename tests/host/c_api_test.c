/* The C ABI, used from C (this file is compiled as C99: the header must be C). */
#include <pthread.h>
#include <stdio.h>
#include <string.h>

#include "depthcue/host/depthcue_c.h"

/* Written by the SDK's callback thread, read by the test's: under the lock. */
struct counter {
  pthread_mutex_t mu;
  int frames;
};

static void on_frame(const depthcue_frame* f, void* user) {
  struct counter* c = (struct counter*)user;
  if (f->size > 0 && f->width == 160) {
    pthread_mutex_lock(&c->mu);
    c->frames++;
    pthread_mutex_unlock(&c->mu);
  }
}

static int frames_counted(struct counter* c) {
  int n;
  pthread_mutex_lock(&c->mu);
  n = c->frames;
  pthread_mutex_unlock(&c->mu);
  return n;
}

/* Returns 0 on success, or the number of the failed check. Writes the reason to why. */
int depthcue_c_api_test(const char* uri, char* why, size_t why_len) {
  depthcue_device* dev = NULL;
  depthcue_subscription* sub = NULL;
  depthcue_subscription* cbsub = NULL;
  depthcue_frame f;
  char buf[4096];
  size_t len = 0;
  struct counter count;
  int i;
  memset(&count, 0, sizeof count);
  pthread_mutex_init(&count.mu, NULL);
#define CHECK(n, cond)                                                          \
  do {                                                                          \
    if (!(cond)) {                                                              \
      snprintf(why, why_len, "check %d (%s): %s", n, #cond, depthcue_last_error()); \
      if (cbsub) depthcue_unsubscribe(cbsub);                                   \
      if (sub) depthcue_unsubscribe(sub);                                       \
      if (dev) depthcue_disconnect(dev);                                        \
      pthread_mutex_destroy(&count.mu);                                         \
      return n;                                                                 \
    }                                                                           \
  } while (0)

  CHECK(1, depthcue_connect("tcp://127.0.0.1", &dev) == DEPTHCUE_INVALID_ARGUMENT);
  CHECK(2, strstr(depthcue_last_error(), "no port") != NULL);
  CHECK(3, depthcue_connect(uri, &dev) == DEPTHCUE_OK && dev != NULL);
  CHECK(4, depthcue_is_connected(dev) == 1);
  CHECK(5, depthcue_get_info_json(dev, buf, sizeof buf, &len) == DEPTHCUE_OK && strstr(buf, "depthcue-sim") != NULL);
  CHECK(6, depthcue_get_info_json(dev, buf, 4, &len) == DEPTHCUE_INVALID_ARGUMENT && len > 4 && strlen(buf) == 3);
  CHECK(7, depthcue_set_focus_distance_m(dev, 3.0f) == DEPTHCUE_OK);
  CHECK(8, depthcue_get(dev, "focus.distance_m", buf, sizeof buf, NULL) == DEPTHCUE_OK && strcmp(buf, "3") == 0);
  CHECK(9, depthcue_set(dev, "dof.aperture_mm=-1") == DEPTHCUE_INVALID_ARGUMENT);
  CHECK(10, strstr(depthcue_last_error(), "dof.aperture_mm") != NULL);
  CHECK(11, depthcue_set_effect(dev, "usm", 0) == DEPTHCUE_OK);
  CHECK(12, depthcue_get(dev, "usm.enabled", buf, sizeof buf, NULL) == DEPTHCUE_OK && strcmp(buf, "off") == 0);
  CHECK(13, depthcue_set_effect(dev, "sparkle", 1) == DEPTHCUE_INVALID_ARGUMENT);
  CHECK(14, depthcue_get(dev, "nope", buf, sizeof buf, NULL) == DEPTHCUE_NOT_FOUND);
  CHECK(15, depthcue_subscribe(dev, 9, DEPTHCUE_CODEC_RAW, 0.0f, 4, &sub) == DEPTHCUE_INVALID_ARGUMENT);
  CHECK(16, depthcue_subscribe(dev, DEPTHCUE_STREAM_ENHANCED, DEPTHCUE_CODEC_RAW, 0.0f, 4, &sub) == DEPTHCUE_OK);
  for (i = 0; i < 3; ++i) {
    CHECK(17, depthcue_next_frame(sub, 10000, &f) == DEPTHCUE_OK);
    CHECK(18, f.width == 160 && f.height == 120 && f.pixel_format == DEPTHCUE_PIXEL_RGB8 &&
                  f.size == (size_t)160 * 120 * 3 && f.row_stride_bytes == 160 * 3 && f.data != NULL);
  }
  CHECK(19, depthcue_subscribe_callback(dev, DEPTHCUE_STREAM_RAW_LEFT, DEPTHCUE_CODEC_RAW, 0.0f, on_frame, &count,
                                        &cbsub) == DEPTHCUE_OK);
  CHECK(20, depthcue_next_frame(cbsub, 10, &f) == DEPTHCUE_FAILED_PRECONDITION);
  for (i = 0; i < 1000 && frames_counted(&count) < 2; ++i) depthcue_next_frame(sub, 10, &f);
  CHECK(21, frames_counted(&count) >= 2);
  CHECK(22, depthcue_get_statistics_json(dev, buf, sizeof buf, NULL) == DEPTHCUE_OK &&
                strstr(buf, "frames_processed") != NULL);
  {
    const float bad[4] = {0.25f, 0.5f, 0.0f, 0.5f};
    const float roi[4] = {0.125f, 0.5f, 0.75f, 0.5f};
    CHECK(25, depthcue_set_focus_nearest(dev, bad) == DEPTHCUE_INVALID_ARGUMENT);
    CHECK(26, strstr(depthcue_last_error(), "focus.roi.w = 0 is out of range") != NULL);
    CHECK(27, depthcue_set_focus_nearest(dev, roi) == DEPTHCUE_OK);
    CHECK(28, depthcue_get(dev, "focus.mode", buf, sizeof buf, NULL) == DEPTHCUE_OK && strcmp(buf, "nearest") == 0);
    CHECK(29, depthcue_get(dev, "focus.roi.x", buf, sizeof buf, NULL) == DEPTHCUE_OK && strcmp(buf, "0.125") == 0);
    CHECK(30, depthcue_set_focus_nearest(dev, NULL) == DEPTHCUE_OK);
    CHECK(31, depthcue_set_focus_nearest(NULL, roi) == DEPTHCUE_INVALID_ARGUMENT);
  }
  CHECK(23, depthcue_reset(dev) == DEPTHCUE_OK);
  depthcue_unsubscribe(cbsub);
  cbsub = NULL;
  depthcue_unsubscribe(sub);
  sub = NULL;
  depthcue_disconnect(dev);
  dev = NULL;
  CHECK(24, depthcue_set(NULL, "a=b") == DEPTHCUE_INVALID_ARGUMENT);
  pthread_mutex_destroy(&count.mu);
  return 0;
#undef CHECK
}

/* The calibration calls: `good` fits the 160x120 test pattern, `big` is for 640x120. */
int depthcue_c_api_calibration_test(const char* uri, const char* good, const char* big, char* why, size_t why_len) {
  depthcue_device* dev = NULL;
  char buf[4096];
#define CHECK(n, cond)                                                              \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      snprintf(why, why_len, "check %d (%s): %s", n, #cond, depthcue_last_error()); \
      if (dev) depthcue_disconnect(dev);                                            \
      return n;                                                                     \
    }                                                                               \
  } while (0)
  CHECK(1, depthcue_connect(uri, &dev) == DEPTHCUE_OK);
  CHECK(2, depthcue_get(dev, "calibration", buf, sizeof buf, NULL) == DEPTHCUE_OK && strcmp(buf, "none") == 0);
  CHECK(3, depthcue_load_calibration(dev, big, 0) == DEPTHCUE_INVALID_ARGUMENT);
  CHECK(4, strstr(depthcue_last_error(), "calibration.width") != NULL);
  CHECK(5, depthcue_load_calibration(dev, "/nonexistent/calib.txt", 0) == DEPTHCUE_NOT_FOUND);
  CHECK(6, strstr(depthcue_last_error(), "/nonexistent/calib.txt") != NULL);
  CHECK(7, depthcue_load_calibration(dev, NULL, 0) == DEPTHCUE_INVALID_ARGUMENT);
  CHECK(8, depthcue_load_calibration(dev, good, 0) == DEPTHCUE_OK);
  CHECK(9, depthcue_get(dev, "calibration", buf, sizeof buf, NULL) == DEPTHCUE_OK &&
               strstr(buf, "\"width\":160") != NULL && strstr(buf, "\"rectified\":true") != NULL);
  CHECK(10, depthcue_get(dev, "calibration.left.fx", buf, sizeof buf, NULL) == DEPTHCUE_OK && strcmp(buf, "200") == 0);
  CHECK(11, depthcue_clear_calibration(dev) == DEPTHCUE_OK);
  CHECK(12, depthcue_get(dev, "calibration", buf, sizeof buf, NULL) == DEPTHCUE_OK && strcmp(buf, "none") == 0);
  CHECK(13, depthcue_clear_calibration(NULL) == DEPTHCUE_INVALID_ARGUMENT);
  depthcue_disconnect(dev);
  return 0;
#undef CHECK
}
