#include "depthcue/protocol/auth.h"

#include <fcntl.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <openssl/rand.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <set>
#include <sstream>

namespace depthcue::protocol {

const char* to_string(Role r) {
  switch (r) {
    case Role::kNone: return "none";
    case Role::kViewer: return "viewer";
    case Role::kInstaller: return "installer";
  }
  return "none";
}

Status parse_role(const std::string& text, Role* out) {
  if (text == "none") *out = Role::kNone;
  else if (text == "viewer") *out = Role::kViewer;
  else if (text == "installer") *out = Role::kInstaller;
  else return {StatusCode::kInvalidArgument, "role '" + text.substr(0, 64) + "' is not viewer or installer"};
  return Status::ok();
}

Status check_key_id(const std::string& id) {
  if (id.empty()) return {StatusCode::kInvalidArgument, "the key id is empty"};
  if (id.size() > kMaxKeyIdBytes)
    return {StatusCode::kInvalidArgument,
            "the key id is " + std::to_string(id.size()) + " bytes long (at most " + std::to_string(kMaxKeyIdBytes) + ")"};
  for (unsigned char c : id) {
    if (!(std::isalnum(c) || c == '.' || c == '_' || c == '-')) {
      char b[8];
      std::snprintf(b, sizeof b, "0x%02x", c);
      return {StatusCode::kInvalidArgument, std::string("the key id holds the byte ") + b +
                                                " (only A-Z, a-z, 0-9, '.', '_' and '-' are allowed)"};
    }
  }
  return Status::ok();
}

std::string to_hex(const std::string& bytes) {
  static const char* d = "0123456789abcdef";
  std::string out;
  out.reserve(bytes.size() * 2);
  for (unsigned char c : bytes) {
    out += d[c >> 4];
    out += d[c & 15];
  }
  return out;
}

namespace {

bool from_hex(const std::string& hex, std::string* out) {
  if (hex.size() % 2) return false;
  out->clear();
  auto nib = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  for (std::size_t i = 0; i < hex.size(); i += 2) {
    const int a = nib(hex[i]), b = nib(hex[i + 1]);
    if (a < 0 || b < 0) return false;
    out->push_back(static_cast<char>(a * 16 + b));
  }
  return true;
}

std::string errno_text() { return std::strerror(errno); }

}  // namespace

Status parse_credentials(const std::string& text, const std::string& origin, std::vector<Credential>* out) {
  out->clear();
  std::istringstream in(text);
  std::string line;
  int n = 0;
  std::set<std::string> seen;
  while (std::getline(in, line)) {
    ++n;
    const std::string where = origin + " line " + std::to_string(n);
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    std::istringstream words(line);
    std::vector<std::string> w;
    for (std::string x; words >> x;) w.push_back(x);
    if (w.empty()) continue;
    if (w.size() != 3)
      return {StatusCode::kBadFormat, where + ": expected KEY_ID ROLE SECRET, found " + std::to_string(w.size()) +
                                          " words"};
    Credential c;
    if (Status s = check_key_id(w[0]); !s.is_ok()) return {StatusCode::kBadFormat, where + ": " + s.message()};
    c.key_id = w[0];
    if (!parse_role(w[1], &c.role).is_ok() || c.role == Role::kNone)
      return {StatusCode::kBadFormat, where + ": role '" + w[1].substr(0, 64) + "' is not viewer or installer"};
    if (w[2].size() != 2 * kSecretBytes || !from_hex(w[2], &c.secret))
      return {StatusCode::kBadFormat, where + ": the secret of " + c.key_id + " is not " +
                                          std::to_string(2 * kSecretBytes) + " hexadecimal digits"};
    if (!seen.insert(c.key_id).second)
      return {StatusCode::kBadFormat, where + ": key id " + c.key_id + " appears twice"};
    out->push_back(std::move(c));
  }
  return Status::ok();
}

std::string format_credentials(const std::vector<Credential>& list, const std::string& comment) {
  std::string out;
  std::istringstream in(comment);
  for (std::string line; std::getline(in, line);) out += "# " + line + "\n";
  for (const auto& c : list) out += c.key_id + " " + to_string(c.role) + " " + to_hex(c.secret) + "\n";
  return out;
}

Status check_private_file(int fd, const std::string& path) {
  struct stat st {};
  if (::fstat(fd, &st) != 0) return {StatusCode::kIoError, path + ": " + errno_text()};
  if (!S_ISREG(st.st_mode)) return {StatusCode::kPermissionDenied, path + " is not a regular file"};
  if (st.st_uid != ::geteuid())
    return {StatusCode::kPermissionDenied, path + " belongs to user " + std::to_string(st.st_uid) +
                                               ", not to this one (" + std::to_string(::geteuid()) + ")"};
  if (st.st_mode & 077) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    return {StatusCode::kPermissionDenied, path + " holds secrets but the group or others may read or change it (mode " +
                                               mode + "): chmod 600 " + path};
  }
  return Status::ok();
}

Status read_credentials_file(const std::string& path, std::vector<Credential>* out) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
  if (fd < 0) {
    if (errno == ENOENT) return {StatusCode::kNotFound, path + " does not exist"};
    if (errno == ELOOP) return {StatusCode::kPermissionDenied, path + " is a symbolic link (not followed)"};
    return {StatusCode::kIoError, path + ": " + errno_text()};
  }
  Status s = check_private_file(fd, path);
  std::string text;
  if (s.is_ok()) {
    char buf[4096];
    for (;;) {
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        s = {StatusCode::kIoError, path + ": " + errno_text()};
        break;
      }
      if (n == 0) break;
      text.append(buf, static_cast<std::size_t>(n));
      if (text.size() > (1u << 20)) {
        s = {StatusCode::kBadFormat, path + " is larger than 1 MiB: not a credentials file"};
        break;
      }
    }
  }
  ::close(fd);
  if (!s.is_ok()) return s;
  s = parse_credentials(text, path, out);
  OPENSSL_cleanse(text.data(), text.size());
  return s;
}

Status read_credential_file(const std::string& path, Credential* out) {
  std::vector<Credential> list;
  if (Status s = read_credentials_file(path, &list); !s.is_ok()) return s;
  if (list.size() != 1)
    return {StatusCode::kBadFormat, path + " holds " + std::to_string(list.size()) +
                                        " credentials; a client's credentials file holds exactly one"};
  *out = std::move(list.front());
  return Status::ok();
}

Status write_credentials_file(const std::string& path, const std::vector<Credential>& list,
                              const std::string& comment) {
  std::string suffix;
  if (Status s = random_bytes(6, &suffix); !s.is_ok()) return s;
  const auto slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash + 1);
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  const std::string tmp = (slash == std::string::npos ? "" : dir) + "." + base + "." + to_hex(suffix) + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0600);
  if (fd < 0) return {StatusCode::kIoError, tmp + ": " + errno_text()};
  std::string text = format_credentials(list, comment);
  Status s;
  ::fchmod(fd, 0600);  // whatever the umask
  for (std::size_t done = 0; done < text.size() && s.is_ok();) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) s = {StatusCode::kIoError, tmp + ": " + errno_text()};
    else done += static_cast<std::size_t>(n);
  }
  OPENSSL_cleanse(text.data(), text.size());
  if (s.is_ok() && ::fsync(fd) != 0) s = {StatusCode::kIoError, tmp + ": " + errno_text()};
  ::close(fd);
  if (s.is_ok() && ::rename(tmp.c_str(), path.c_str()) != 0) s = {StatusCode::kIoError, path + ": " + errno_text()};
  if (!s.is_ok()) {
    ::unlink(tmp.c_str());
    return s;
  }
  if (const int d = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); d >= 0) {
    ::fsync(d);
    ::close(d);
  }
  return Status::ok();
}

Status random_bytes(std::size_t n, std::string* out) {
  out->assign(n, '\0');
  if (n > 0 && RAND_bytes(reinterpret_cast<unsigned char*>(out->data()), static_cast<int>(n)) != 1)
    return {StatusCode::kInternal, "OpenSSL's random generator failed (RAND_bytes)"};
  return Status::ok();
}

Status make_credential(Role role, const std::string& key_id, Credential* out) {
  if (role == Role::kNone) return {StatusCode::kInvalidArgument, "a credential's role is viewer or installer"};
  Credential c;
  c.role = role;
  if (key_id.empty()) {
    std::string r;
    if (Status s = random_bytes(4, &r); !s.is_ok()) return s;
    c.key_id = std::string(to_string(role)) + "-" + to_hex(r);
  } else {
    if (Status s = check_key_id(key_id); !s.is_ok()) return s;
    c.key_id = key_id;
  }
  if (Status s = random_bytes(kSecretBytes, &c.secret); !s.is_ok()) return s;
  *out = std::move(c);
  return Status::ok();
}

std::string hmac_sha256(const std::string& key, const std::string& data) {
  unsigned char mac[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  HMAC(EVP_sha256(), key.data(), static_cast<int>(key.size()), reinterpret_cast<const unsigned char*>(data.data()),
       data.size(), mac, &len);
  return std::string(reinterpret_cast<const char*>(mac), len);
}

std::string auth_proof(const std::string& secret, ProofSide side, const std::string& key_id,
                       const std::string& client_nonce, const std::string& device_nonce, std::uint64_t session_id,
                       const std::string& role) {
  std::string t = "depthcue-auth-v1";
  t += '\0';
  t += side == ProofSide::kClient ? "client" : "device";
  t += '\0';
  t += key_id;
  t += '\0';
  t += client_nonce;
  t += device_nonce;
  for (int i = 0; i < 8; ++i) t += static_cast<char>((session_id >> (8 * i)) & 0xff);
  t += role;
  return hmac_sha256(secret, t);
}

bool proofs_equal(const std::string& a, const std::string& b) {
  if (a.size() != b.size() || a.empty()) return false;
  return CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0;
}

}  // namespace depthcue::protocol
