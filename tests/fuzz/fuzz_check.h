// Invariant checks inside fuzz targets: a broken one aborts, which libFuzzer
// reports as a crash and saves the input for.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

#define DEPTHCUE_FUZZ_CHECK(cond, what)                                                      \
  do {                                                                                       \
    if (!(cond)) {                                                                           \
      std::fprintf(stderr, "fuzz check failed: %s (%s) at %s:%d\n", std::string(what).c_str(), \
                   #cond, __FILE__, __LINE__);                                               \
      std::abort();                                                                          \
    }                                                                                        \
  } while (0)
