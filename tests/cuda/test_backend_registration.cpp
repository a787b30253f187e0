// cuda/pipeline registers itself as the `cuda` backend of make_pipeline: this
// program links depthcue_cuda_pipeline and not depthcue::pipeline_all, and calls
// nothing of the library but make_pipeline, so only the library's own static
// initialiser (kept by its INTERFACE --undefined link option) can have put the
// backend there. Needs no GPU: without one, the request reaches the backend,
// which names what is missing, instead of the registry saying it has none.
#include <gtest/gtest.h>

#include <string>

#include "depthcue/backends.h"

namespace depthcue {
namespace {

TEST(CudaBackendRegistration, LinkingTheLibraryRegistersTheBackend) {
  ASSERT_TRUE(has_pipeline_backend(Backend::kCuda));
  EXPECT_TRUE(built_with_cuda());
  Status s;
  std::string note;
  auto p = make_pipeline(Backend::kCuda, &s, &note);
  if (p) {  // a usable GPU
    EXPECT_TRUE(s.is_ok()) << s.to_string();
    EXPECT_STREQ(p->name(), "cuda");
    return;
  }
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  EXPECT_FALSE(s.message().empty());
  EXPECT_EQ(s.message().find("no CUDA backend"), std::string::npos) << s.message();
  auto a = make_pipeline(Backend::kAuto, &s, &note);
  ASSERT_TRUE(a);
  EXPECT_STREQ(a->name(), "cpu");
  EXPECT_NE(note.find("backend auto: using the CPU"), std::string::npos) << note;
}

}  // namespace
}  // namespace depthcue
