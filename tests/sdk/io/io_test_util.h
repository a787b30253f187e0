// Shared helpers of the I/O tests: a scratch folder per test and the paths of
// the real stereo files.
#pragma once

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace depthcue::test {

/// A fresh folder under $TMPDIR (or /tmp), removed with its files at the end.
class ScratchDir {
 public:
  ScratchDir() {
    const char* t = std::getenv("TMPDIR");
    std::string tmpl = std::string(t && *t ? t : "/tmp") + "/depthcue-io-test-XXXXXX";
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    if (::mkdtemp(buf.data()) == nullptr) {
      ADD_FAILURE() << "mkdtemp failed for " << tmpl;
      return;
    }
    path_ = buf.data();
  }
  ~ScratchDir() {
    if (path_.empty()) return;
    for (const auto& f : files()) ::unlink((path_ + "/" + f).c_str());
    ::rmdir(path_.c_str());
  }
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }
  /// Every entry of the folder, hidden ones too (not . and ..).
  std::vector<std::string> files() const {
    std::vector<std::string> out;
    if (DIR* d = ::opendir(path_.c_str())) {
      while (dirent* e = ::readdir(d)) {
        const std::string n = e->d_name;
        if (n != "." && n != "..") out.push_back(n);
      }
      ::closedir(d);
    }
    return out;
  }

 private:
  std::string path_;
};

inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(f.good()) << path;
}
inline std::string read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}
inline bool exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

/// Little- or big-endian bytes of a float.
inline std::string float_bytes(float v, bool little) {
  unsigned char b[4];
  std::uint32_t u;
  std::memcpy(&u, &v, 4);
  for (int i = 0; i < 4; ++i) b[little ? i : 3 - i] = static_cast<unsigned char>(u >> (8 * i));
  return std::string(reinterpret_cast<char*>(b), 4);
}

/// The project's shared stereo data (`../shared/data/stereo`, or
/// $DEPTHCUE_STEREO_DATA), or "" when it is not on this machine.
inline std::string shared_stereo_dir() {
  if (const char* e = std::getenv("DEPTHCUE_STEREO_DATA"); e && *e) return e;
  const std::string d = std::string(DEPTHCUE_SOURCE_DIR) + "/../shared/data/stereo";
  return exists(d + "/README.md") ? d : "";
}
/// A file of the shared stereo data, or "" (the caller skips) when absent.
inline std::string shared_stereo_file(const std::string& rel) {
  const std::string d = shared_stereo_dir();
  if (d.empty() || !exists(d + "/" + rel)) return "";
  return d + "/" + rel;
}
/// A file of the committed test data (tests/data), always present in a checkout.
inline std::string test_data_file(const std::string& rel) { return std::string(DEPTHCUE_TEST_DATA_DIR) + "/" + rel; }

}  // namespace depthcue::test
