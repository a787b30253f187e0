// depthcue: authentication of the control protocol (docs/SECURITY.md): the roles,
// the credentials and their files, and the proofs of the handshake's
// challenge-response (control.proto, "Handshake").
//
// A credential is a key id, a role and a 32-byte random secret. The client names
// the key and sends a fresh nonce in its HELLO; the device answers with a fresh
// nonce of its own (AUTH_CHALLENGE); each side then proves that it knows the
// secret with an HMAC-SHA256 over both nonces, the key id and the session id
// (auth_proof). The secret never travels; a recorded proof is worth nothing on
// another connection, whose device nonce differs.
//
// Credentials files (the one a client holds, and the device's store of every
// credential it accepts) are text, one credential per line:
//
//   # comments and blank lines are ignored
//   installer-5f3a9c1e installer 64-hex-digit-secret
//
// They hold secrets: they are written with mode 0600 and read only if they are
// regular files of this user that neither the group nor others may read.
//
// Thread-safety: pure functions and value types.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "depthcue/status.h"

namespace depthcue::protocol {

/// What a connection may do. Each role includes the ones below it.
enum class Role {
  kNone = 0,       ///< nothing: unauthenticated, on a listener that needs credentials
  kViewer = 1,     ///< get_info, get_config, get_statistics, subscribe, unsubscribe, snapshot
  kInstaller = 2,  ///< also set_config (the calibration included), save_config, reset_config
};
const char* to_string(Role r);  ///< "none", "viewer", "installer"
/// "none", "viewer" or "installer"; kInvalidArgument naming the text otherwise.
Status parse_role(const std::string& text, Role* out);
inline bool role_allows(Role have, Role need) { return static_cast<int>(have) >= static_cast<int>(need); }

constexpr std::size_t kSecretBytes = 32;
constexpr std::size_t kNonceBytes = 32;
constexpr std::size_t kProofBytes = 32;
constexpr std::size_t kMaxKeyIdBytes = 64;

struct Credential {
  std::string key_id;        ///< [1, 64] bytes of [A-Za-z0-9._-]
  Role role = Role::kNone;   ///< viewer or installer
  std::string secret;        ///< kSecretBytes raw bytes
};

/// kInvalidArgument naming the fault: empty, too long, or a character outside [A-Za-z0-9._-].
Status check_key_id(const std::string& key_id);

/// Parses credentials text (see above). `origin` names the source in messages
/// ("FILE line 3: ..."). kBadFormat for a bad line, a duplicate key id or a role
/// other than viewer and installer.
Status parse_credentials(const std::string& text, const std::string& origin, std::vector<Credential>* out);
/// The text of `list`, after `comment` (each of its lines prefixed with "# ").
std::string format_credentials(const std::vector<Credential>& list, const std::string& comment);

/// Checks that the open file `fd` (named `path`) may hold secrets: a regular file
/// owned by this user with no permission bits for the group or others.
/// kPermissionDenied naming the file, its mode and the fix ("chmod 600 FILE").
Status check_private_file(int fd, const std::string& path);
/// Reads every credential of a file (not following a symbolic link) after
/// check_private_file. kNotFound when it does not exist.
Status read_credentials_file(const std::string& path, std::vector<Credential>* out);
/// A client's credential: a file of exactly one credential.
Status read_credential_file(const std::string& path, Credential* out);
/// Writes `list` to `path` atomically (a temporary file of mode 0600 in the same
/// folder, flushed, then renamed over it).
Status write_credentials_file(const std::string& path, const std::vector<Credential>& list,
                              const std::string& comment);

/// `n` bytes from OpenSSL's CSPRNG; kInternal if it fails.
Status random_bytes(std::size_t n, std::string* out);
/// A new credential of `role` with a random secret; an empty `key_id` gets
/// "ROLE-" and 8 random hex digits.
Status make_credential(Role role, const std::string& key_id, Credential* out);

std::string to_hex(const std::string& bytes);

/// HMAC-SHA256 (OpenSSL).
std::string hmac_sha256(const std::string& key, const std::string& data);

enum class ProofSide { kClient, kDevice };
/// The handshake's proof: HMAC-SHA256(secret, "depthcue-auth-v1" NUL side NUL
/// key_id NUL client_nonce device_nonce session_id [role]), side "client" or
/// "device", session_id 8 bytes little-endian, `role` (the device's proof only:
/// the role it grants) appended as text.
std::string auth_proof(const std::string& secret, ProofSide side, const std::string& key_id,
                       const std::string& client_nonce, const std::string& device_nonce, std::uint64_t session_id,
                       const std::string& role = {});
/// Equal in constant time (CRYPTO_memcmp): how long it takes tells nothing of
/// where two proofs of the same length differ.
bool proofs_equal(const std::string& a, const std::string& b);

}  // namespace depthcue::protocol
