// The authentication primitives of sdk/protocol (auth.h): HMAC-SHA256 against
// RFC 4231, what the handshake's proofs bind, the credentials files (format,
// refusals, mode 0600, files others may read or links refused).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <string>

#include "depthcue/protocol/auth.h"

namespace depthcue::protocol {
namespace {

class TempFolder {
 public:
  TempFolder() {
    char t[] = "/tmp/depthcue-auth.XXXXXX";
    path_ = ::mkdtemp(t);
  }
  ~TempFolder() { std::system(("rm -rf '" + path_ + "'").c_str()); }
  std::string file(const std::string& n) const { return path_ + "/" + n; }

 private:
  std::string path_;
};

void write(const std::string& path, const std::string& text, mode_t mode) {
  { std::ofstream(path, std::ios::trunc) << text; }
  ::chmod(path.c_str(), mode);
}

mode_t mode_of(const std::string& path) {
  struct stat st {};
  ::stat(path.c_str(), &st);
  return st.st_mode & 07777;
}

TEST(Auth, HmacSha256MatchesRfc4231) {
  // RFC 4231, test case 2.
  EXPECT_EQ("5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843",
            to_hex(hmac_sha256("Jefe", "what do ya want for nothing?")));
}

TEST(Auth, AProofBindsTheSideBothNoncesTheKeyTheSessionAndTheRole) {
  const std::string secret(kSecretBytes, 's'), cn(kNonceBytes, 'c'), dn(kNonceBytes, 'd');
  const std::string p = auth_proof(secret, ProofSide::kClient, "k1", cn, dn, 7);
  EXPECT_EQ(kProofBytes, p.size());
  EXPECT_EQ(p, auth_proof(secret, ProofSide::kClient, "k1", cn, dn, 7));
  EXPECT_NE(p, auth_proof(secret, ProofSide::kDevice, "k1", cn, dn, 7));
  EXPECT_NE(p, auth_proof(secret, ProofSide::kClient, "k2", cn, dn, 7));
  EXPECT_NE(p, auth_proof(secret, ProofSide::kClient, "k1", std::string(kNonceBytes, 'x'), dn, 7));
  EXPECT_NE(p, auth_proof(secret, ProofSide::kClient, "k1", cn, std::string(kNonceBytes, 'x'), 7));
  EXPECT_NE(p, auth_proof(secret, ProofSide::kClient, "k1", cn, dn, 8));
  EXPECT_NE(p, auth_proof(std::string(kSecretBytes, 't'), ProofSide::kClient, "k1", cn, dn, 7));
  EXPECT_NE(auth_proof(secret, ProofSide::kDevice, "k1", cn, dn, 7, "viewer"),
            auth_proof(secret, ProofSide::kDevice, "k1", cn, dn, 7, "installer"));
  EXPECT_TRUE(proofs_equal(p, auth_proof(secret, ProofSide::kClient, "k1", cn, dn, 7)));
  EXPECT_FALSE(proofs_equal(p, std::string(p.size(), '\0')));
  EXPECT_FALSE(proofs_equal(p, p.substr(0, 31)));
  EXPECT_FALSE(proofs_equal("", ""));
}

TEST(Auth, RandomSecretsAndKeyIds) {
  Credential a, b;
  ASSERT_TRUE(make_credential(Role::kInstaller, "", &a).is_ok());
  ASSERT_TRUE(make_credential(Role::kInstaller, "", &b).is_ok());
  EXPECT_EQ(kSecretBytes, a.secret.size());
  EXPECT_NE(a.secret, b.secret);
  EXPECT_NE(a.key_id, b.key_id);
  EXPECT_EQ(0u, a.key_id.rfind("installer-", 0)) << a.key_id;
  EXPECT_TRUE(check_key_id(a.key_id).is_ok());
  EXPECT_EQ(StatusCode::kInvalidArgument, make_credential(Role::kNone, "", &a).code());
  EXPECT_EQ(StatusCode::kInvalidArgument, make_credential(Role::kViewer, "bad id", &a).code());
  EXPECT_FALSE(check_key_id(std::string(65, 'a')).is_ok());
  EXPECT_FALSE(check_key_id("").is_ok());
  EXPECT_TRUE(check_key_id("viewer-1.rear_display").is_ok());
}

TEST(Auth, CredentialsTextRoundTripsAndBadLinesAreNamed) {
  Credential v, i;
  ASSERT_TRUE(make_credential(Role::kViewer, "rear", &v).is_ok());
  ASSERT_TRUE(make_credential(Role::kInstaller, "tech", &i).is_ok());
  const std::string text = format_credentials({v, i}, "two keys\nof the device");
  EXPECT_EQ(0u, text.find("# two keys\n# of the device\n")) << text;
  std::vector<Credential> back;
  ASSERT_TRUE(parse_credentials(text, "store", &back).is_ok());
  ASSERT_EQ(2u, back.size());
  EXPECT_EQ("rear", back[0].key_id);
  EXPECT_EQ(Role::kViewer, back[0].role);
  EXPECT_EQ(v.secret, back[0].secret);
  EXPECT_EQ(Role::kInstaller, back[1].role);

  const std::string hex(64, 'a');
  Status s = parse_credentials("\n# c\nk1 viewer " + hex + "\nk2 admin " + hex + "\n", "F", &back);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_NE(std::string::npos, s.message().find("F line 4: role 'admin' is not viewer or installer")) << s.message();
  s = parse_credentials("k1 viewer abc\n", "F", &back);
  EXPECT_NE(std::string::npos, s.message().find("F line 1: the secret of k1 is not 64 hexadecimal digits"))
      << s.message();
  s = parse_credentials("k1 viewer " + hex + "\nk1 installer " + hex + "\n", "F", &back);
  EXPECT_NE(std::string::npos, s.message().find("key id k1 appears twice")) << s.message();
  s = parse_credentials("k1 none " + hex + "\n", "F", &back);
  EXPECT_EQ(StatusCode::kBadFormat, s.code()) << "a credential of role none would grant nothing";
  s = parse_credentials("k1 viewer\n", "F", &back);
  EXPECT_NE(std::string::npos, s.message().find("expected KEY_ID ROLE SECRET")) << s.message();
}

TEST(Auth, CredentialsFilesAreWrittenPrivateAndRefusedWhenOthersMayRead) {
  TempFolder d;
  Credential c;
  ASSERT_TRUE(make_credential(Role::kInstaller, "tech", &c).is_ok());
  const std::string f = d.file("tech.cred");
  const mode_t old = ::umask(0);  // a careless umask: the file is 0600 all the same
  Status s = write_credentials_file(f, {c}, "x");
  ::umask(old);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(0600u, mode_of(f));
  Credential back;
  ASSERT_TRUE(read_credential_file(f, &back).is_ok());
  EXPECT_EQ(c.secret, back.secret);

  ::chmod(f.c_str(), 0644);
  s = read_credential_file(f, &back);
  EXPECT_EQ(StatusCode::kPermissionDenied, s.code());
  EXPECT_NE(std::string::npos, s.message().find("mode 0644")) << s.message();
  EXPECT_NE(std::string::npos, s.message().find("chmod 600 " + f)) << s.message();
  ::chmod(f.c_str(), 0640);
  EXPECT_EQ(StatusCode::kPermissionDenied, read_credential_file(f, &back).code()) << "group-readable";
  ::chmod(f.c_str(), 0600);

  const std::string link = d.file("link.cred");
  ASSERT_EQ(0, ::symlink(f.c_str(), link.c_str()));
  s = read_credential_file(link, &back);
  EXPECT_EQ(StatusCode::kPermissionDenied, s.code());
  EXPECT_NE(std::string::npos, s.message().find("symbolic link")) << s.message();
  EXPECT_EQ(StatusCode::kNotFound, read_credential_file(d.file("none"), &back).code());

  Credential other;
  ASSERT_TRUE(make_credential(Role::kViewer, "", &other).is_ok());
  ASSERT_TRUE(write_credentials_file(d.file("two"), {c, other}, "").is_ok());
  s = read_credential_file(d.file("two"), &back);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_NE(std::string::npos, s.message().find("exactly one")) << s.message();
  // An empty store is a store: it accepts nobody.
  write(d.file("empty"), "# nothing yet\n", 0600);
  std::vector<Credential> none;
  EXPECT_TRUE(read_credentials_file(d.file("empty"), &none).is_ok());
  EXPECT_TRUE(none.empty());
}

}  // namespace
}  // namespace depthcue::protocol
