// depthcue-soak: a process's resident memory, open files and threads, read from
// /proc/PID (status: VmRSS, Threads; fd: one entry per open descriptor).
#pragma once

#include <sys/types.h>

#include "growth.h"

namespace depthcue::soak {

/// False when the process is gone (or /proc cannot be read).
bool sample_process(pid_t pid, double t_s, ResourceSample* out);

}  // namespace depthcue::soak
