#include "configfs.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

namespace depthcue::usb {
namespace {

// /proc/mounts escapes blanks and backslashes as \ooo.
std::string unescape_mount_field(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '\\' && i + 3 < s.size()) {
      const std::string oct = s.substr(i + 1, 3);
      if (oct.find_first_not_of("01234567") == std::string::npos) {
        out += static_cast<char>(std::strtol(oct.c_str(), nullptr, 8));
        i += 3;
        continue;
      }
    }
    out += s[i];
  }
  return out;
}

std::string real_path(const std::string& p) {
  char buf[PATH_MAX];
  return ::realpath(p.c_str(), buf) ? std::string(buf) : p;
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ' || s.back() == '\r' || s.back() == '\t')) s.pop_back();
  return s;
}

bool read_file(const std::string& path, std::string* out) {
  std::ifstream f(path);
  if (!f) return false;
  std::stringstream ss;
  ss << f.rdbuf();
  *out = ss.str();
  return true;
}

Status write_file(const std::string& path, const std::string& text) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) return {StatusCode::kIoError, "open " + path + ": " + std::strerror(errno)};
  const ssize_t n = ::write(fd, text.data(), text.size());
  const int e = errno;
  ::close(fd);
  if (n != static_cast<ssize_t>(text.size()))
    return {StatusCode::kIoError, "writing '" + trim(text) + "' to " + path + ": " + std::strerror(e)};
  return Status::ok();
}

std::vector<std::string> list_dir(const std::string& dir) {
  std::vector<std::string> out;
  DIR* d = ::opendir(dir.c_str());
  if (!d) return out;
  while (dirent* e = ::readdir(d))
    if (e->d_name[0] != '.') out.emplace_back(e->d_name);
  ::closedir(d);
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

std::string find_gadget_of_functionfs(const std::string& ffs_dir) {
  std::ifstream mounts("/proc/self/mounts");
  const std::string want = real_path(ffs_dir);
  std::string line, instance, configfs = "/sys/kernel/config";
  bool have_configfs = false;
  while (std::getline(mounts, line)) {
    std::istringstream ls(line);
    std::string dev, mnt, type;
    ls >> dev >> mnt >> type;
    if (type == "functionfs" && unescape_mount_field(mnt) == want) instance = unescape_mount_field(dev);
    if (type == "configfs" && !have_configfs) {
      configfs = unescape_mount_field(mnt);
      have_configfs = true;
    }
  }
  if (instance.empty()) return "";
  const std::string root = configfs + "/usb_gadget";
  for (const std::string& g : list_dir(root)) {
    struct stat st {};
    if (::stat((root + "/" + g + "/functions/ffs." + instance).c_str(), &st) == 0) return root + "/" + g;
  }
  return "";
}

Status set_gadget_serial(const std::string& gadget_dir, const std::string& serial) {
  if (serial.empty() || serial.size() > 126 || serial.find_first_of("\n\r") != std::string::npos)
    return {StatusCode::kInvalidArgument, "usb serial '" + serial + "' must be 1..126 characters on one line"};
  const std::string dir = gadget_dir + "/strings/0x409";
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST)
    return {StatusCode::kIoError, "mkdir " + dir + ": " + std::strerror(errno)};
  std::string now;
  if (read_file(dir + "/serialnumber", &now) && trim(now) == serial) return Status::ok();
  return write_file(dir + "/serialnumber", serial + "\n");
}

Status bind_gadget(const std::string& gadget_dir, const std::string& udc, std::string* bound) {
  std::string current;
  if (!read_file(gadget_dir + "/UDC", &current))
    return {StatusCode::kNotFound, gadget_dir + "/UDC cannot be read: is " + gadget_dir + " a configfs gadget?"};
  current = trim(current);
  if (!current.empty()) {
    *bound = current;
    return Status::ok();
  }
  std::string name = udc;
  if (udc == "auto") {
    const std::vector<std::string> udcs = list_dir("/sys/class/udc");
    if (udcs.empty())
      return {StatusCode::kNotFound, "no USB device controller in /sys/class/udc (is the UDC driver loaded? "
                                     "dummy_hcd provides one for tests)"};
    name = udcs.front();
  } else {
    struct stat st {};
    if (::stat(("/sys/class/udc/" + udc).c_str(), &st) != 0)
      return {StatusCode::kNotFound, "no USB device controller '" + udc + "' in /sys/class/udc"};
  }
  Status s = write_file(gadget_dir + "/UDC", name + "\n");
  if (!s.is_ok())
    return {StatusCode::kIoError, "binding gadget " + gadget_dir + " to UDC " + name + " failed: " + s.message() +
                                      " (is the UDC taken by another gadget, or a function not ready?)"};
  *bound = name;
  return Status::ok();
}

Status unbind_gadget(const std::string& gadget_dir) {
  std::string current;
  if (!read_file(gadget_dir + "/UDC", &current) || trim(current).empty()) return Status::ok();
  return write_file(gadget_dir + "/UDC", "\n");
}

}  // namespace depthcue::usb
