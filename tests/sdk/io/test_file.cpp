// All-or-nothing writes and whole-file reads (depthcue/io/file.h).
#include "depthcue/io/file.h"

#include <sys/stat.h>

#include <gtest/gtest.h>

#include "io_test_util.h"

namespace depthcue::io {
namespace {

using test::ScratchDir;

TEST(File, ReadMissingFileIsNotFoundAndNamesIt) {
  ScratchDir dir;
  std::vector<std::uint8_t> b;
  const Status s = read_file(dir.file("nope.bin"), &b);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find(dir.file("nope.bin")), std::string::npos) << s.message();
}

TEST(File, ReadFolderIsAnError) {
  ScratchDir dir;
  std::vector<std::uint8_t> b;
  const Status s = read_file(dir.path(), &b);
  EXPECT_EQ(s.code(), StatusCode::kIoError);
  EXPECT_NE(s.message().find("folder"), std::string::npos) << s.message();
}

TEST(File, AFifoWithoutAWriterDoesNotHang) {
  ScratchDir dir;
  ASSERT_EQ(0, ::mkfifo(dir.file("fifo").c_str(), 0600));
  std::vector<std::uint8_t> b;
  // Opening it would wait for a writer forever; it reads as empty instead.
  ASSERT_TRUE(read_file(dir.file("fifo"), &b).is_ok());
  EXPECT_TRUE(b.empty());
}

TEST(File, ReadRejectsFilesAboveTheLimit) {
  ScratchDir dir;
  test::write_bytes(dir.file("big"), std::string(100, 'x'));
  std::vector<std::uint8_t> b;
  EXPECT_EQ(read_file(dir.file("big"), &b, 99).code(), StatusCode::kBadFormat);
  ASSERT_TRUE(read_file(dir.file("big"), &b, 100).is_ok());
  EXPECT_EQ(b.size(), 100u);
}

TEST(File, AtomicWriteReplacesAndLeavesNoTemporary) {
  ScratchDir dir;
  const std::string p = dir.file("out.bin");
  test::write_bytes(p, "old content");
  ASSERT_TRUE(write_file_atomically(p, "new", 3).is_ok());
  EXPECT_EQ(test::read_bytes(p), "new");
  EXPECT_EQ(dir.files(), std::vector<std::string>{"out.bin"});
}

TEST(File, AtomicWriteHonoursTheUmask) {
  ScratchDir dir;
  const mode_t old = ::umask(022);
  ASSERT_TRUE(write_file_atomically(dir.file("m"), "x", 1).is_ok());
  ::umask(old);
  struct stat st {};
  ASSERT_EQ(::stat(dir.file("m").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0644u);
}

TEST(File, WriteIntoMissingFolderNamesTheTarget) {
  ScratchDir dir;
  const std::string p = dir.file("no/such/folder/out.png");
  const Status s = write_file_atomically(p, "x", 1);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find(p), std::string::npos) << s.message();
}

TEST(File, WriteOntoAFolderFails) {
  ScratchDir dir;
  const Status s = write_file_atomically(dir.path(), "x", 1);
  EXPECT_FALSE(s.is_ok());
  EXPECT_NE(s.message().find("folder"), std::string::npos) << s.message();
}

TEST(File, PendingFileWithoutCommitLeavesNothing) {
  ScratchDir dir;
  {
    PendingFile f;
    ASSERT_TRUE(PendingFile::create(dir.file("a.png"), &f).is_ok());
    EXPECT_TRUE(test::exists(f.temp_path()));
    EXPECT_EQ(f.temp_path().rfind(dir.path() + "/", 0), 0u) << "temporary file must be in the target's folder";
    ASSERT_TRUE(f.write("abc", 3).is_ok());
  }
  EXPECT_TRUE(dir.files().empty());
}

TEST(File, PendingFileCommitRenames) {
  ScratchDir dir;
  PendingFile f;
  ASSERT_TRUE(PendingFile::create(dir.file("a.png"), &f).is_ok());
  EXPECT_EQ(f.commit().code(), StatusCode::kFailedPrecondition) << "nothing written yet";
  ASSERT_TRUE(f.write("first", 5).is_ok());
  ASSERT_TRUE(f.write("abc", 3).is_ok());  // replaces, does not append
  EXPECT_FALSE(test::exists(dir.file("a.png")));
  ASSERT_TRUE(f.commit().is_ok());
  EXPECT_EQ(test::read_bytes(dir.file("a.png")), "abc");
  EXPECT_EQ(dir.files(), std::vector<std::string>{"a.png"});
}

TEST(File, PendingFileMoves) {
  ScratchDir dir;
  std::vector<PendingFile> files;
  for (const char* n : {"x", "y"}) {
    PendingFile f;
    ASSERT_TRUE(PendingFile::create(dir.file(n), &f).is_ok());
    files.push_back(std::move(f));
  }
  for (auto& f : files) ASSERT_TRUE(f.write("1", 1).is_ok());
  for (auto& f : files) ASSERT_TRUE(f.commit().is_ok());
  EXPECT_EQ(dir.files().size(), 2u);
  EXPECT_TRUE(test::exists(dir.file("x")));
  EXPECT_TRUE(test::exists(dir.file("y")));
}

TEST(File, LowerExtension) {
  EXPECT_EQ(lower_extension("a/b/Disp.PFM"), ".pfm");
  EXPECT_EQ(lower_extension("a.b/c"), "");
  EXPECT_EQ(lower_extension(".hidden"), "");
  EXPECT_EQ(lower_extension("x.tar.gz"), ".gz");
}

}  // namespace
}  // namespace depthcue::io
