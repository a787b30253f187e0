/* depthcue host SDK, C ABI (docs/SDK.md, "C"). For integrators who cannot take
 * C++. A thin layer over depthcue::host::Device: same reconnection, same
 * thread-safety (every function may be called from any thread), same errors.
 *
 * Errors: every function that can fail returns a depthcue_status (0 = OK, the
 * codes are depthcue::StatusCode's). depthcue_last_error() gives the one-line
 * message of the last failure *in the calling thread* (never NULL).
 *
 * Ownership: depthcue_connect() and depthcue_subscribe*() hand out handles that
 * the caller releases with depthcue_disconnect() / depthcue_unsubscribe().
 * Release every subscription before its device. A depthcue_frame filled by
 * depthcue_next_frame() points into the subscription's memory and stays valid
 * until the next depthcue_next_frame() on the same subscription or its release;
 * one passed to a callback is valid during the call only.
 *
 * Callbacks run on SDK threads (one per subscription; events on one thread of
 * their own); they must not call depthcue_unsubscribe() on their own
 * subscription or depthcue_disconnect(). */
#ifndef DEPTHCUE_HOST_DEPTHCUE_C_H_
#define DEPTHCUE_HOST_DEPTHCUE_C_H_

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum depthcue_status {
  DEPTHCUE_OK = 0,
  DEPTHCUE_INVALID_ARGUMENT = 1,   /* a value out of range; the message names the field */
  DEPTHCUE_NOT_FOUND = 2,
  DEPTHCUE_UNAVAILABLE = 3,        /* not connected, refused, or not in this build */
  DEPTHCUE_IO_ERROR = 4,
  DEPTHCUE_BAD_FORMAT = 5,
  DEPTHCUE_FAILED_PRECONDITION = 6,/* e.g. protocol version mismatch */
  DEPTHCUE_INTERNAL = 7,
  DEPTHCUE_TIMEOUT = 8,
  DEPTHCUE_ABORTED = 9,            /* a conditional set whose generation is stale */
  DEPTHCUE_PERMISSION_DENIED = 10  /* credentials refused, or the connection's role may not do this */
} depthcue_status;

typedef enum depthcue_stream {
  DEPTHCUE_STREAM_ENHANCED = 1,
  DEPTHCUE_STREAM_DISPARITY = 2,
  DEPTHCUE_STREAM_RAW_LEFT = 3
} depthcue_stream;

/* DEPTHCUE_CODEC_H264: each frame's data is one access unit, Annex-B (start codes);
 * a subscription's frames in order are an H.264 stream (the first carries the SPS
 * and PPS). The device's defaults (20000 kbit/s, 7-frame intra refresh); max_rate_fps
 * must be 0. docs/PROTOCOL.md, "H.264". */
typedef enum depthcue_codec { DEPTHCUE_CODEC_RAW = 1, DEPTHCUE_CODEC_JPEG = 2, DEPTHCUE_CODEC_H264 = 3 } depthcue_codec;

typedef enum depthcue_pixel_format {
  DEPTHCUE_PIXEL_RGB8 = 1,          /* 3 bytes per pixel, R G B */
  DEPTHCUE_PIXEL_GRAY8 = 2,
  DEPTHCUE_PIXEL_DISPARITY_F32 = 3  /* float32 px; < 0 = missing */
} depthcue_pixel_format;

typedef struct depthcue_device depthcue_device;
typedef struct depthcue_subscription depthcue_subscription;

typedef struct depthcue_frame {
  uint32_t subscription_id;
  int stream;                     /* depthcue_stream */
  uint64_t capture_sequence;      /* the source's frame number */
  uint64_t output_sequence;       /* processed-frame number, contiguous on the device */
  int64_t capture_time_unix_ns;
  int64_t receive_time_unix_ns;
  int width;                      /* px */
  int height;
  int pixel_format;               /* depthcue_pixel_format */
  int codec;                      /* depthcue_codec */
  uint32_t row_stride_bytes;      /* raw only; 0 for JPEG */
  uint64_t config_generation;
  uint64_t dropped_on_device;     /* frames this subscription lost on the device so far */
  const uint8_t* data;            /* payload: raw rows, JPEG bytes or an H.264 access unit */
  size_t size;
  int stale;                      /* 1: not live, the last good frame repeated while the camera is lost */
  /* Appended fields: the struct grew, so a program built against an older header must be rebuilt. */
  int plain;                      /* 1: the plain camera picture, no depth cues (see plain_reason) */
  int plain_reason;               /* depthcue_plain_reason; DEPTHCUE_PLAIN_NONE when not plain */
  uint64_t content_hash;          /* hash of a sample of the camera image as captured; 0 = not said */
  double age_ms;                  /* exposure -> arrival here, ms, exposure on the host clock (what LATE compares) */
} depthcue_frame;

typedef enum depthcue_plain_reason {
  DEPTHCUE_PLAIN_NONE = 0,
  DEPTHCUE_PLAIN_COLD_START = 1,   /* the depth-cue pipeline is not ready yet */
  DEPTHCUE_PLAIN_FAULT = 2,        /* re-initialising after a processing (GPU) fault */
  DEPTHCUE_PLAIN_DEADLINE = 3,     /* the enhancement missed the device's per-frame deadline */
  DEPTHCUE_PLAIN_NO_PROCESSOR = 4  /* the device has no depth-cue pipeline */
} depthcue_plain_reason;

typedef enum depthcue_event_kind {
  DEPTHCUE_EVENT_CAMERA_LOST = 1,
  DEPTHCUE_EVENT_CAMERA_BACK = 2,
  DEPTHCUE_EVENT_CONFIG_CHANGED = 3,
  DEPTHCUE_EVENT_STREAM_STATE = 4,
  DEPTHCUE_EVENT_PROCESSING_FAULT = 5,
  DEPTHCUE_EVENT_PROCESSING_RECOVERED = 6,
  /* Raised by the SDK itself (docs/SDK.md, "Frozen, late, stalled"), once when the
   * condition starts (raised = 1) and once when it clears (raised = 0). */
  DEPTHCUE_EVENT_FROZEN = 7,   /* frames keep coming, the camera picture does not change */
  DEPTHCUE_EVENT_LATE = 8,     /* a frame older than the limit on arrival (default 200 ms) */
  DEPTHCUE_EVENT_STALLED = 9   /* no frame for longer than the limit (default 500 ms) */
} depthcue_event_kind;

typedef struct depthcue_event {
  int kind;                   /* depthcue_event_kind */
  int raised;                 /* FROZEN, LATE, STALLED: 1 raised, 0 cleared; 1 for the others */
  uint32_t subscription_id;   /* STREAM_STATE: the device's; FROZEN, LATE, STALLED: depthcue_subscription_id() */
  int stream;                 /* depthcue_stream of STREAM_STATE, FROZEN, LATE, STALLED */
  uint64_t event_sequence;    /* the device's (0 for the SDK's own events) */
  int64_t time_unix_ns;       /* the device's clock; the host's for FROZEN, LATE, STALLED */
  double duration_ms;         /* FROZEN: unchanged for; LATE: the frame's age; STALLED: since the last frame */
  const char* text;           /* the detail (reason, source, ...); valid during the call */
  const char* description;    /* one line for a log; valid during the call */
} depthcue_event;

typedef void (*depthcue_event_callback)(const depthcue_event* event, void* user);

typedef void (*depthcue_frame_callback)(const depthcue_frame* frame, void* user);

/* The message of the calling thread's last failure ("" if none). */
const char* depthcue_last_error(void);
/* "0.1.0" */
const char* depthcue_version(void);

/* Connects to "tcp://HOST:PORT", "usb://VID:PID" or "usb://serial/SERIAL" (reconnects by itself afterwards). */
depthcue_status depthcue_connect(const char* uri, depthcue_device** out);
/* Connects with credentials (docs/SECURITY.md): credentials_file is a file made by
 * `depthcue-ctl credentials create` (one credential, mode 0600; a file others may
 * read is refused). NULL: the file named by the environment variable
 * DEPTHCUE_CREDENTIALS, or none where it is unset. Refused credentials:
 * DEPTHCUE_PERMISSION_DENIED. Without credentials, a device listening on anything
 * but loopback gives the connection no role: every request then fails with
 * DEPTHCUE_PERMISSION_DENIED naming the role it needs. */
depthcue_status depthcue_connect_with_credentials(const char* uri, const char* credentials_file,
                                                  depthcue_device** out);
/* What the connection may do: "installer", "viewer" or "none" (never NULL). */
const char* depthcue_role(depthcue_device* device);
void depthcue_disconnect(depthcue_device* device);
/* 1 if connected now, 0 while reconnecting or failed. */
int depthcue_is_connected(depthcue_device* device);

/* Text results are written to buf (capacity cap, always NUL-terminated when cap > 0);
 * *len (if not NULL) receives the full length. DEPTHCUE_INVALID_ARGUMENT if it
 * did not fit (buf then holds a truncated copy). */
depthcue_status depthcue_get_info_json(depthcue_device* device, char* buf, size_t cap, size_t* len);
depthcue_status depthcue_get_statistics_json(depthcue_device* device, char* buf, size_t cap, size_t* len);
/* A configuration value by dotted path ("focus.distance_m"; "" = all, as JSON). */
depthcue_status depthcue_get(depthcue_device* device, const char* path, char* buf, size_t cap, size_t* len);
/* One assignment "PATH=VALUE" ("dof.enabled=off"). */
depthcue_status depthcue_set(depthcue_device* device, const char* assignment);
depthcue_status depthcue_set_focus_distance_m(depthcue_device* device, float metres);
/* Focus mode nearest: the device follows the nearest obstacle in the region of
 * interest. roi: NULL (keep the device's) or 4 floats x, y, w, h, normalised to
 * the picture (x, y in [0, 1], w, h in (0, 1], x + w and y + h at most 1); a bad
 * one is DEPTHCUE_INVALID_ARGUMENT naming the field ("focus.roi.w = 0 is out of
 * range (0, 1]"). Where it focused and why: depthcue_get_statistics_json's
 * "focus". */
depthcue_status depthcue_set_focus_nearest(depthcue_device* device, const float* roi);
/* effect: "dof", "contrast", "usm" or "desat". */
depthcue_status depthcue_set_effect(depthcue_device* device, const char* effect, int on);
depthcue_status depthcue_save(depthcue_device* device);
/* The defaults for every setting but the calibration (not saved). */
depthcue_status depthcue_reset(depthcue_device* device);

/* The stereo calibration. The installed one, as JSON or "none": depthcue_get(device,
 * "calibration", ...). depthcue_load_calibration reads FILE here (KITTI
 * calib_cam_to_cam.txt, Middlebury calib.txt; OpenCV YAML/XML only where this
 * library has OpenCV, else DEPTHCUE_UNAVAILABLE), installs it (the device's refusal
 * names the field, e.g. "calibration.width = 640 is not the camera's width ...")
 * and, with save != 0, saves the configuration on the device. */
depthcue_status depthcue_load_calibration(depthcue_device* device, const char* path, int save);
depthcue_status depthcue_clear_calibration(depthcue_device* device);

/* Queue mode: frames wait (latest frame wins, host_queue_depth of them) for depthcue_next_frame(). */
depthcue_status depthcue_subscribe(depthcue_device* device, int stream, int codec, float max_rate_fps,
                                   int host_queue_depth, depthcue_subscription** out);
/* Callback mode. */
depthcue_status depthcue_subscribe_callback(depthcue_device* device, int stream, int codec, float max_rate_fps,
                                            depthcue_frame_callback callback, void* user,
                                            depthcue_subscription** out);
/* Waits at most timeout_ms. DEPTHCUE_TIMEOUT if none came; DEPTHCUE_NOT_FOUND when the stream ended. */
depthcue_status depthcue_next_frame(depthcue_subscription* sub, int timeout_ms, depthcue_frame* out);
uint64_t depthcue_dropped_on_host(depthcue_subscription* sub);
/* The SDK's number of the subscription: the subscription_id of its FROZEN, LATE and STALLED events. */
uint32_t depthcue_subscription_id(depthcue_subscription* sub);

/* Events of the device and of the SDK's picture watch, on one SDK thread; NULL
 * callback: none. The callback must return quickly (events wait behind it). */
depthcue_status depthcue_set_event_callback(depthcue_device* device, depthcue_event_callback callback, void* user);
/* The picture watch's limits (every subscription's watch starts afresh): FROZEN
 * after frozen_frames consecutive frames of the same picture spanning
 * frozen_after_ms; LATE above late_after_ms of age; STALLED after stalled_after_ms
 * without a frame. A value < 0 keeps the current one, 0 switches that check off
 * (frozen_after_ms 0: the frame count alone). DEPTHCUE_INVALID_ARGUMENT names the
 * field. Defaults: 3 frames, 500 ms, 200 ms, 500 ms. */
depthcue_status depthcue_set_picture_watch(depthcue_device* device, int frozen_frames, int frozen_after_ms,
                                           int late_after_ms, int stalled_after_ms);
void depthcue_unsubscribe(depthcue_subscription* sub);

#ifdef __cplusplus
}
#endif

#endif /* DEPTHCUE_HOST_DEPTHCUE_C_H_ */
