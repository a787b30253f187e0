// depthcue: the device's configuration: one validated object, generation
// numbers, conditional sets, and persistence (docs/DEVICE.md, "Configuration").
//
// The running configuration is an immutable snapshot (shared_ptr<const>); a
// change builds a new snapshot, validates it as a whole and swaps it in, so the
// frame loop, which takes the current snapshot once per frame, never sees a
// half-made change, and a refused change leaves everything as it was. The
// generation starts at 1 and grows by one with every change that alters a value
// (a set that changes nothing keeps it).
//
// Persistence (save()/load()): `<dir>/config.json` holds the saved configuration
// as protobuf JSON; it is written atomically (a temporary file, fsync, rename,
// then an fsync of the folder), and each successful save also refreshes
// `<dir>/config.last-good.json` the same way. load() takes config.json; if it is
// missing it starts from the defaults; if it is corrupt or invalid it keeps it
// as config.json.corrupt, takes the last-good copy, and failing that the
// defaults, and says which in origin(). A saved calibration that the device's
// validator refuses (another camera size) is dropped alone, with a warning. It
// never fails the service.
//
// Thread-safety: thread-safe.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "depthcue/protocol/types.h"
#include "depthcue/status.h"

namespace depthcue::device {

struct ConfigSnapshot {
  protocol::DeviceConfig config;
  std::uint64_t generation = 0;
};

class ConfigStore {
 public:
  /// `dir` empty: no persistence (save() is kFailedPrecondition).
  explicit ConfigStore(std::string dir);

  /// Loads the saved configuration (see above). Call once, before serving.
  /// First removes the temporary files of saves that were cut short
  /// (".config.json.<hex>.tmp"); a config.json that is not a regular file (a
  /// symbolic link, which is not followed, a FIFO, a device) is refused as
  /// corrupt is.
  void load();
  /// The stale temporary files of this folder's saves, removed; how many.
  int remove_stale_temporaries();
  /// How the running configuration came to be: "saved (<path>)",
  /// "last-good (<why config.json was not used>)", "defaults (<why>)".
  std::string origin() const;
  /// Warnings of load() (a corrupt file), for the log.
  std::vector<std::string> load_warnings() const;

  std::shared_ptr<const ConfigSnapshot> current() const;

  /// A device-specific check run on every candidate after validate() (e.g. "this
  /// build has no stereo matcher"); sets *field on refusal.
  using Validator = std::function<Status(const protocol::DeviceConfig&, std::string* field)>;
  void set_validator(Validator v);
  /// Called after every accepted change that altered something (outside the lock).
  using Listener = std::function<void(const ConfigSnapshot&, const std::vector<std::string>& paths,
                                      const std::string& changed_by)>;
  void set_listener(Listener l);

  /// Builds the candidate with `change(current, &candidate)` (which may refuse),
  /// checks `if_generation` against the current generation (kAborted "generation
  /// is 7, the change was made against 5"), validates the candidate, swaps it in.
  /// *result: the snapshot after the call; *changed: the leaf paths that changed.
  using Change = std::function<Status(const protocol::DeviceConfig& current, protocol::DeviceConfig* next,
                                      std::string* field)>;
  Status update(const Change& change, const std::uint64_t* if_generation, const std::string& changed_by,
                std::shared_ptr<const ConfigSnapshot>* result, std::vector<std::string>* changed,
                std::string* field);
  /// Replaces the running configuration by the defaults (not saved), except the
  /// calibration, which stays (it belongs to the camera).
  Status reset(const std::string& changed_by, std::shared_ptr<const ConfigSnapshot>* result);
  /// Writes the running configuration to `<dir>/config.json` (and last-good).
  Status save(std::string* path, std::uint64_t* generation);

  const std::string& dir() const { return dir_; }
  std::string config_path() const;
  std::string last_good_path() const;

 private:
  void swap_in(const protocol::DeviceConfig& next, std::vector<std::string>* changed,
               std::shared_ptr<const ConfigSnapshot>* result);
  std::string dir_;
  mutable std::mutex mu_;        // guards current_, origin_, warnings_, validator_, listener_
  std::mutex save_mu_;           // one save at a time
  std::shared_ptr<const ConfigSnapshot> current_;
  std::string origin_ = "defaults (not loaded)";
  std::vector<std::string> warnings_;
  Validator validator_;
  Listener listener_;
};

/// Writes `bytes` to `path` atomically and durably: temporary file in the same
/// folder, fsync, rename, fsync of the folder.
Status write_file_durably(const std::string& path, const std::string& bytes);

}  // namespace depthcue::device
