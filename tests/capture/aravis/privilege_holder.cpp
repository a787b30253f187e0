// A GigE Vision client that crashes: it opens the camera named on its command
// line, takes its control privilege and exits without giving it back (_exit,
// no cleanup), as a process that died would. The camera keeps the privilege
// for its heartbeat timeout (3 s for Aravis's fake camera).
//
//   depthcue_aravis_privilege_holder DEVICE_ID_OR_ADDRESS [HEARTBEAT_TIMEOUT_MS]
// With a heartbeat timeout it first sets the camera's heartbeat timeout (how
// long the camera keeps a silent controller's privilege).
// Exit status: 0 it held the privilege when it died; 2 it could not get it or
// set the timeout; 1 usage.
#include <arv.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>

int main(int argc, char** argv) {
  if (argc != 2 && argc != 3) {
    std::fprintf(stderr, "usage: %s DEVICE_ID_OR_ADDRESS [HEARTBEAT_TIMEOUT_MS]\n", argv[0]);
    return 1;
  }
  GError* error = nullptr;
  ArvCamera* camera = arv_camera_new(argv[1], &error);
  if (camera == nullptr) {
    std::fprintf(stderr, "cannot open %s: %s\n", argv[1], error != nullptr ? error->message : "?");
    _exit(2);
  }
  const bool held = arv_camera_is_gv_device(camera) && arv_gv_device_is_controller(ARV_GV_DEVICE(arv_camera_get_device(camera)));
  if (held && argc == 3) {
    // The GigE Vision bootstrap register "Heartbeat timeout" (0x0938, ms).
    arv_device_write_register(arv_camera_get_device(camera), 0x0938, static_cast<guint32>(std::atoll(argv[2])),
                              &error);
    if (error != nullptr) {
      std::fprintf(stderr, "cannot set the heartbeat timeout: %s\n", error->message);
      _exit(2);
    }
  }
  std::printf("%s\n", held ? "held" : "not held");
  std::fflush(stdout);
  _exit(held ? 0 : 2);  // no g_object_unref: the privilege is not given back
}
