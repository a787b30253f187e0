#include "depthcue/device/config_store.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <vector>

#include "depthcue/io/file.h"
#include "depthcue/protocol/adapter.h"

namespace depthcue::device {


namespace {

std::string utc_now_rfc3339() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

const char* file_kind(mode_t m) {
  if (S_ISDIR(m)) return "a folder";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISSOCK(m)) return "a socket";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  return "not a regular file";
}

// Reads a configuration file, which must be a regular file: a symbolic link is
// not followed (it could point at a file whose bytes would then show in
// config_origin), and a FIFO or device is refused without blocking on it.
Status read_text(const std::string& path, std::string* out) {
  constexpr std::size_t kMaxBytes = 1u << 20;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) {
    const int e = errno;
    if (e == ELOOP) return {StatusCode::kIoError, path + " is a symbolic link: not followed (a configuration must be a regular file)"};
    return {e == ENOENT ? StatusCode::kNotFound : StatusCode::kIoError, path + ": cannot open: " + std::strerror(e)};
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const std::string kind = file_kind(st.st_mode);
    ::close(fd);
    return {StatusCode::kIoError, path + " is " + kind + ", not a regular file: refused"};
  }
  if (static_cast<std::uint64_t>(st.st_size) > kMaxBytes) {
    ::close(fd);
    return {StatusCode::kBadFormat, path + ": file is " + std::to_string(st.st_size) + " bytes, more than the " +
                                        std::to_string(kMaxBytes) + " bytes accepted"};
  }
  std::string text;
  char chunk[1 << 14];
  for (;;) {
    const ssize_t n = ::read(fd, chunk, sizeof chunk);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      return {StatusCode::kIoError, path + ": read failed: " + std::strerror(e)};
    }
    if (n == 0) break;
    if (text.size() + static_cast<std::size_t>(n) > kMaxBytes) {
      ::close(fd);
      return {StatusCode::kBadFormat, path + ": file is larger than the " + std::to_string(kMaxBytes) + " bytes accepted"};
    }
    text.append(chunk, static_cast<std::size_t>(n));
  }
  ::close(fd);
  *out = std::move(text);
  return Status::ok();
}

// Whether anything (a dangling symbolic link too) has this name.
bool exists(const std::string& path) {
  struct stat st {};
  return ::lstat(path.c_str(), &st) == 0;
}

// ".<name>.<12 hex digits>.tmp": a temporary file of io::write_file_atomically for
// <name> (PendingFile), left behind when the process died between create and rename.
bool is_temporary_of(const std::string& entry, const std::string& name) {
  const std::string head = "." + name + ".";
  if (entry.size() != head.size() + 12 + 4 || entry.rfind(head, 0) != 0 ||
      entry.compare(entry.size() - 4, 4, ".tmp") != 0)
    return false;
  for (std::size_t i = head.size(); i < head.size() + 12; ++i)
    if (!std::isxdigit(static_cast<unsigned char>(entry[i]))) return false;
  return true;
}

}  // namespace

Status write_file_durably(const std::string& path, const std::string& bytes) {
  Status s = io::write_file_atomically(path, bytes.data(), bytes.size());
  if (!s.is_ok()) return s;
  // The rename is durable only once the folder's entry is on disk.
  const auto slash = path.rfind('/');
  const std::string folder = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  return Status::ok();
}

ConfigStore::ConfigStore(std::string dir) : dir_(std::move(dir)) {
  auto s = std::make_shared<ConfigSnapshot>();
  s->generation = 1;
  current_ = s;
}

std::string ConfigStore::config_path() const { return dir_ + "/config.json"; }
std::string ConfigStore::last_good_path() const { return dir_ + "/config.last-good.json"; }

int ConfigStore::remove_stale_temporaries() {
  if (dir_.empty()) return 0;
  DIR* d = ::opendir(dir_.c_str());
  if (!d) return 0;
  int removed = 0;
  while (const dirent* e = ::readdir(d)) {
    const std::string n = e->d_name;
    if (!is_temporary_of(n, "config.json") && !is_temporary_of(n, "config.last-good.json")) continue;
    struct stat st {};
    const std::string p = dir_ + "/" + n;
    if (::lstat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::unlink(p.c_str()) == 0) ++removed;
  }
  ::closedir(d);
  return removed;
}

void ConfigStore::load() {
  std::vector<std::string> warnings;
  std::string origin;
  protocol::DeviceConfig loaded;
  // Saves cut short (kill -9 between the temporary file and its rename) leave
  // their temporary files behind; nothing else writes them, so at start-up
  // they are stale.
  if (const int n = remove_stale_temporaries(); n > 0)
    warnings.push_back("removed " + std::to_string(n) + " temporary file" + (n == 1 ? "" : "s") +
                       " of an interrupted save from " + dir_);
  if (dir_.empty()) {
    origin = "defaults (no config folder)";
  } else {
    std::string text;
    Status s = read_text(config_path(), &text);
    if (s.is_ok()) s = protocol::persisted_config_from_json(text, &loaded);
    if (s.is_ok()) {
      origin = "saved (" + config_path() + ")";
    } else {
      std::string why;
      if (s.code() == StatusCode::kNotFound && !exists(config_path())) {
        why = "no saved configuration in " + dir_;
      } else {
        why = config_path() + " is unusable: " + s.message();
        warnings.push_back(why);
        // Keep the bad file for inspection; the next save writes a good one.
        ::rename(config_path().c_str(), (config_path() + ".corrupt").c_str());
      }
      std::string lg;
      Status l = read_text(last_good_path(), &lg);
      if (l.is_ok()) l = protocol::persisted_config_from_json(lg, &loaded);
      if (l.is_ok()) {
        origin = "last-good (" + why + "; using " + last_good_path() + ")";
        if (s.code() != StatusCode::kNotFound) warnings.push_back("using the last good configuration " + last_good_path());
      } else {
        loaded = protocol::DeviceConfig{};
        if (exists(last_good_path())) {
          warnings.push_back(last_good_path() + " is unusable too: " + l.message());
          origin = "defaults (" + why + "; " + last_good_path() + " is unusable: " + l.message() + ")";
        } else {
          origin = "defaults (" + why + ")";
        }
        if (s.code() != StatusCode::kNotFound || exists(last_good_path()))
          warnings.push_back("starting from the default configuration");
      }
    }
  }
  // A loaded configuration must also pass the device's own check (e.g. a saved
  // stereo.source that this build cannot serve).
  Validator validator;
  {
    std::lock_guard<std::mutex> lock(mu_);
    validator = validator_;
  }
  if (validator) {
    std::string field;
    Status v = validator(loaded, &field);
    if (!v.is_ok() && loaded.calibration && field.rfind("calibration", 0) == 0) {
      // A calibration that does not fit this camera (another size, a build that
      // cannot rectify) costs only the calibration, not the other settings.
      warnings.push_back("the saved calibration is refused here (" + v.message() + "): starting without one");
      origin += "; its calibration refused: " + v.message();
      loaded.calibration.reset();
      v = validator(loaded, &field);
    }
    if (!v.is_ok()) {
      warnings.push_back("the loaded configuration is refused here (" + v.message() + "): using the defaults");
      origin = "defaults (loaded configuration refused: " + v.message() + ")";
      loaded = protocol::DeviceConfig{};
    }
  }
  auto snap = std::make_shared<ConfigSnapshot>();
  snap->config = loaded;
  {
    std::lock_guard<std::mutex> lock(mu_);
    snap->generation = current_->generation;
    current_ = snap;
    origin_ = origin;
    warnings_ = warnings;
  }
}

std::string ConfigStore::origin() const {
  std::lock_guard<std::mutex> lock(mu_);
  return origin_;
}

std::vector<std::string> ConfigStore::load_warnings() const {
  std::lock_guard<std::mutex> lock(mu_);
  return warnings_;
}

std::shared_ptr<const ConfigSnapshot> ConfigStore::current() const {
  std::lock_guard<std::mutex> lock(mu_);
  return current_;
}

void ConfigStore::set_validator(Validator v) {
  std::lock_guard<std::mutex> lock(mu_);
  validator_ = std::move(v);
}

void ConfigStore::set_listener(Listener l) {
  std::lock_guard<std::mutex> lock(mu_);
  listener_ = std::move(l);
}

void ConfigStore::swap_in(const protocol::DeviceConfig& next, std::vector<std::string>* changed,
                          std::shared_ptr<const ConfigSnapshot>* result) {
  // Called with mu_ held.
  std::vector<std::string> paths = protocol::changed_paths(current_->config, next);
  if (!paths.empty()) {
    auto snap = std::make_shared<ConfigSnapshot>();
    snap->config = next;
    snap->generation = current_->generation + 1;
    current_ = snap;
  }
  if (result) *result = current_;
  if (changed) *changed = paths;
}

Status ConfigStore::update(const Change& change, const std::uint64_t* if_generation, const std::string& changed_by,
                           std::shared_ptr<const ConfigSnapshot>* result, std::vector<std::string>* changed,
                           std::string* field) {
  std::vector<std::string> paths;
  std::shared_ptr<const ConfigSnapshot> after;
  Listener listener;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (if_generation && *if_generation != current_->generation) {
      if (field) *field = "set_config.if_generation";
      if (result) *result = current_;
      return {StatusCode::kAborted, "configuration generation is " + std::to_string(current_->generation) +
                                        ", the change was made against " + std::to_string(*if_generation) +
                                        ": read it again and retry"};
    }
    protocol::DeviceConfig next;
    std::string f;
    Status s = change(current_->config, &next, &f);
    if (s.is_ok()) s = protocol::validate(next, &f);
    if (s.is_ok() && validator_) s = validator_(next, &f);
    if (!s.is_ok()) {
      if (field) *field = f;
      if (result) *result = current_;
      return s;
    }
    swap_in(next, &paths, &after);
    listener = listener_;
  }
  if (result) *result = after;
  if (changed) *changed = paths;
  if (field) field->clear();
  if (listener && !paths.empty()) listener(*after, paths, changed_by);
  return Status::ok();
}

Status ConfigStore::reset(const std::string& changed_by, std::shared_ptr<const ConfigSnapshot>* result) {
  std::vector<std::string> changed;
  std::string field;
  return update(
      [](const protocol::DeviceConfig& current, protocol::DeviceConfig* next, std::string*) {
        // The calibration belongs to the camera, not to the settings a reset
        // undoes: it stays (a `calibration` update without a value removes it).
        *next = protocol::DeviceConfig{};
        next->calibration = current.calibration;
        next->previous_calibration = current.previous_calibration;
        return Status::ok();
      },
      nullptr, changed_by, result, &changed, &field);
}

Status ConfigStore::save(std::string* path, std::uint64_t* generation) {
  if (dir_.empty())
    return {StatusCode::kFailedPrecondition, "this device has no config folder (start depthcued with --config-dir)"};
  std::lock_guard<std::mutex> one_at_a_time(save_mu_);
  const auto snap = current();
  const std::string json = protocol::persisted_config_to_json(snap->config, utc_now_rfc3339());
  Status s = write_file_durably(config_path(), json);
  if (!s.is_ok()) return s;
  // Read it back before it becomes the last good copy.
  std::string back;
  protocol::DeviceConfig check;
  s = read_text(config_path(), &back);
  if (s.is_ok()) s = protocol::persisted_config_from_json(back, &check);
  if (!s.is_ok()) return {StatusCode::kIoError, config_path() + " does not read back: " + s.message()};
  s = write_file_durably(last_good_path(), json);
  if (!s.is_ok()) return s;
  if (path) *path = config_path();
  if (generation) *generation = snap->generation;
  return Status::ok();
}

}  // namespace depthcue::device
