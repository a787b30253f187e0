#!/usr/bin/env python3
"""Roles on the set-up page and its calibration wizard, over real HTTP.

Starts the real depthcued with --web on a network address (0.0.0.0: its peers
must log in) and a credential store holding an installer's and a viewer's key,
on the synthetic unrectified rig showing a chessboard. Logs in as the page's
script does (the protocol's HMAC-SHA256 challenge-response, computed here with
python3's hmac) and checks that viewing needs a viewer, changing an installer,
that a refusal names the role and changes nothing (as depthcue-ctl sees it),
that wrong or replayed proofs are refused, and that the wizard calibrates,
installs and rolls back (docs/SECURITY.md, docs/FIELD.md).

usage: web_roles_test.py DEPTHCUED DEPTHCUE_CTL
"""
import hashlib
import hmac
import http.cookiejar
import json
import os
import secrets
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.error
import urllib.request

from web_common import wait_for_file  # this folder: the script's own, first on sys.path

DEPTHCUED, CTL = sys.argv[1], sys.argv[2]


def proof(secret, side, key_id, client_nonce, device_nonce, session_id, role=""):
    """protocol/auth.h's auth_proof."""
    t = b"depthcue-auth-v1\0" + side.encode() + b"\0" + key_id.encode() + b"\0" + client_nonce + device_nonce
    return hmac.new(secret, t + session_id + role.encode(), hashlib.sha256).digest()


def read_credential(path):
    with open(path) as f:
        line = [l for l in f.read().splitlines() if l.strip() and not l.startswith("#")][0]
    key_id, role, secret = line.split()
    return key_id, role, bytes.fromhex(secret)


class Browser:
    """One HTTP client with its own cookies."""

    def __init__(self, base):
        self.base = base
        self.opener = urllib.request.build_opener(urllib.request.HTTPCookieProcessor(http.cookiejar.CookieJar()))

    def request(self, method, path, body=None):
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.base + path, data=data if method != "GET" else None, method=method,
                                     headers={"Content-Type": "application/json"})
        try:
            with self.opener.open(req, timeout=60) as r:
                return r.status, r.read()
        except urllib.error.HTTPError as e:
            return e.code, e.read()

    def api(self, method, path, body=None):
        code, data = self.request(method, path, body)
        return code, json.loads(data)

    def challenge(self, key_id):
        nonce = secrets.token_bytes(32)
        code, c = self.api("POST", "/api/login/challenge", {"key_id": key_id, "client_nonce": nonce.hex()})
        assert code == 200, c
        return nonce, c

    def login(self, key_id, secret):
        nonce, c = self.challenge(key_id)
        dn, sid = bytes.fromhex(c["device_nonce"]), bytes.fromhex(c["session_id"])
        body = {"key_id": key_id, "client_nonce": nonce.hex(), "device_nonce": c["device_nonce"],
                "client_proof": proof(secret, "client", key_id, nonce, dn, sid).hex()}
        code, r = self.api("POST", "/api/login", body)
        if code == 200:
            # Mutual: the device knows the secret too, and binds the role it granted.
            expect = proof(secret, "device", key_id, nonce, dn, sid, r["role"]).hex()
            assert r["device_proof"] == expect, "the device's proof does not match"
        return code, r, body


class WebRolesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="depthcue-web-roles-")
        cls.store = os.path.join(cls.tmp, "credentials")
        for role, key, out in (("installer", "tech", "tech.cred"), ("viewer", "display", "display.cred")):
            subprocess.run([CTL, "credentials", "create", "--role", role, "--key-id", key, "--store", cls.store,
                            "--out", os.path.join(cls.tmp, out)], check=True, capture_output=True, timeout=30)
        cls.tech = read_credential(os.path.join(cls.tmp, "tech.cred"))
        cls.display = read_credential(os.path.join(cls.tmp, "display.cred"))
        ready = os.path.join(cls.tmp, "ready.json")
        cls.proc = subprocess.Popen(
            [DEPTHCUED, "--source", "synthetic", "--unrectified", "--calibration-board", "--size", "640x360",
             "--fps", "30", "--stereo", "none", "--backend", "cpu", "--frame-deadline-ms", "0",
             "--listen", "tcp://127.0.0.1:0", "--web", "tcp://0.0.0.0:0", "--credentials-file", cls.store,
             "--discovery-port", "off", "--config-dir", os.path.join(cls.tmp, "config"), "--ready-file", ready,
             "--log-level", "warn"])
        info = wait_for_file(ready, cls.proc)
        port = info["web_url"].rstrip("/").rsplit(":", 1)[1]
        cls.base = "http://127.0.0.1:" + port
        cls.control = info["control_uri"]  # loopback: open, for checking with depthcue-ctl

    @classmethod
    def tearDownClass(cls):
        cls.proc.terminate()
        rc = cls.proc.wait(timeout=30)
        if rc != 0:
            raise RuntimeError("depthcued ended with %d" % rc)

    def ctl(self, *args):
        return subprocess.run([CTL, "--device", self.control] + list(args), check=True, capture_output=True,
                              text=True, timeout=60).stdout.strip()

    def generation(self):
        return json.loads(self.ctl("--json", "get", "focus.distance_m"))["generation"]

    def assert_refused(self, code, r, need, says):
        self.assertEqual(code, 403, r)
        self.assertFalse(r["ok"])
        self.assertEqual(r["needed_role"], need, r)
        self.assertIn("needs role " + need, r["error"])
        self.assertIn(says, r["error"])

    def test_anonymous_sees_the_page_and_nothing_else(self):
        b = Browser(self.base)
        code, page = b.request("GET", "/")
        self.assertEqual(code, 200)
        self.assertIn(b"/api/login/challenge", page)
        code, s = b.api("GET", "/api/session")
        self.assertEqual((code, s["role"], s["login_required"]), (200, "none", True), s)
        before, gen = self.ctl("get", "focus.distance_m"), self.generation()
        for path in ("/api/config", "/api/schema", "/api/stats", "/api/calibration", "/stream/enhanced.jpg"):
            code, data = b.request("GET", path)
            self.assert_refused(code, json.loads(data), "viewer", "has not logged in")
        for path, body in (("/api/set", {"focus.distance_m": 7.5}), ("/api/save", {}), ("/api/reset", {}),
                           ("/api/focus_at", {"x": 0.5, "y": 0.9}), ("/api/calibration/rollback", {})):
            code, r = b.api("POST", path, body)
            self.assert_refused(code, r, "installer", "has not logged in")
        self.assertEqual(self.ctl("get", "focus.distance_m"), before)
        self.assertEqual(self.generation(), gen)

    def test_viewer_views_and_may_not_change(self):
        b = Browser(self.base)
        code, r, _ = b.login(self.display[0], self.display[2])
        self.assertEqual((code, r["role"]), (200, "viewer"), r)
        code, c = b.api("GET", "/api/config")
        self.assertEqual(code, 200, c)
        code, jpeg = b.request("GET", "/stream/enhanced.jpg")
        self.assertEqual(code, 200)
        self.assertTrue(jpeg.startswith(b"\xff\xd8"))
        before, gen = self.ctl("get", "focus.distance_m"), self.generation()
        for path, body in (("/api/set", {"focus.distance_m": 7.5}), ("/api/save", {}), ("/api/reset", {}),
                           ("/api/calibration/start", {}), ("/api/calibration/install", {}),
                           ("/api/config/upload", {"config": {}})):
            code, r = b.api("POST", path, body)
            self.assert_refused(code, r, "installer", "this session (key display) is viewer")
        self.assertEqual(self.ctl("get", "focus.distance_m"), before)
        self.assertEqual(self.generation(), gen)
        # Logged out, it is nobody again.
        self.assertEqual(b.api("POST", "/api/logout", {})[0], 200)
        code, data = b.request("GET", "/api/config")
        self.assertEqual(code, 403)

    def test_installer_changes(self):
        b = Browser(self.base)
        code, r, _ = b.login(self.tech[0], self.tech[2])
        self.assertEqual((code, r["role"]), (200, "installer"), r)
        code, r = b.api("POST", "/api/set", {"focus.distance_m": 6.25})
        self.assertEqual(code, 200, r)
        self.assertEqual(self.ctl("get", "focus.distance_m"), "6.25")
        # A refusal of the value itself still names the field.
        code, r = b.api("POST", "/api/set", {"focus.distance_m": -1})
        self.assertEqual(code, 400, r)
        self.assertEqual(r["field"], "focus.distance_m")

    def test_wrong_unknown_and_replayed_proofs_are_refused(self):
        b = Browser(self.base)
        code, r, _ = b.login(self.tech[0], secrets.token_bytes(32))
        self.assertEqual(code, 403, r)
        self.assertIn("unknown to this device or the proof does not match", r["error"])
        code, r2, _ = b.login("nobody", secrets.token_bytes(32))
        self.assertEqual(code, 403, r2)
        self.assertEqual(r2["error"].replace("nobody", "tech"), r["error"])  # the same answer for both
        code, r, body = b.login(self.display[0], self.display[2])
        self.assertEqual(code, 200, r)
        # The same answer again (a recorded log-in): its challenge is used up.
        other = Browser(self.base)
        code, r = other.api("POST", "/api/login", body)
        self.assertEqual(code, 403, r)
        self.assertIn("no such challenge", r["error"])
        code, data = other.request("GET", "/api/config")
        self.assertEqual(code, 403)
        # A made-up session cookie is nobody.
        forged = Browser(self.base)
        forged.opener.addheaders = [("Cookie", "depthcue_session=" + "ab" * 32)]
        code, data = forged.request("GET", "/api/config")
        self.assertEqual(code, 403)

    def test_wizard_calibrates_installs_and_rolls_back(self):
        truth = json.loads(self.ctl("--json", "calibration", "show"))["calibration"]
        b = Browser(self.base)
        self.assertEqual(b.login(self.tech[0], self.tech[2])[0], 200)
        code, r = b.api("POST", "/api/calibration/start", {"views": 2})
        self.assertEqual((code, r.get("field")), (400, "views"), r)
        self.assertIn("views = 2 is out of range", r["error"])
        code, r = b.api("POST", "/api/calibration/start", {"inner_cols": 9, "inner_rows": 6, "square_mm": 40,
                                                           "views": 8})
        self.assertEqual(code, 200, r)
        code, r = b.api("POST", "/api/calibration/run", {})
        self.assertEqual(code, 409, r)
        captures = 0
        while r.get("views", 0) < 8 and captures < 100:
            code, r = b.api("POST", "/api/calibration/capture", {})
            self.assertEqual(code, 200, r)
            captures += 1
            time.sleep(0.2)
        self.assertEqual(r["views"], 8, r)
        self.assertGreater(r["coverage"]["left_fraction"], 0.3)
        code, r = b.api("POST", "/api/calibration/run", {})
        self.assertEqual(code, 200, r)
        res = r["result"]
        print("wizard: %d captures (refused %s); %s" % (r["captures"], r["refused"], res["summary"]))
        self.assertLessEqual(res["epipolar_rms_px"], 0.3)
        self.assertLess(abs(res["calibration"]["left"]["fx"] / truth["left"]["fx"] - 1), 0.01)
        code, r = b.api("POST", "/api/calibration/install", {"save": True})
        self.assertEqual(code, 200, r)
        got = json.loads(self.ctl("--json", "calibration", "show"))["calibration"]
        self.assertEqual(got, res["calibration"])
        code, r = b.api("POST", "/api/calibration/rollback", {"save": "yes"})
        self.assertEqual((code, r.get("field")), (400, "save"), r)
        code, r = b.api("POST", "/api/calibration/rollback", {"save": False})
        self.assertEqual(code, 200, r)
        self.assertEqual(json.loads(self.ctl("--json", "calibration", "show"))["calibration"], truth)

    def test_wizard_refuses_a_second_step_while_one_runs(self):
        # A capture holds the wizard (its snapshot and the board's detection); meanwhile
        # the state answers, says busy, and a second step is refused at once as busy.
        # The window is a capture's length, so a capture that ends before this client
        # sees it running is tried again (a bounded number of times, then it fails).
        import threading
        b, other = Browser(self.base), Browser(self.base)
        self.assertEqual(b.login(self.tech[0], self.tech[2])[0], 200)
        self.assertEqual(other.login(self.tech[0], self.tech[2])[0], 200)
        code, r = b.api("POST", "/api/calibration/start", {"inner_cols": 9, "inner_rows": 6, "square_mm": 40,
                                                           "views": 8})
        self.assertEqual(code, 200, r)
        self.assertFalse(r["busy"], r)
        seen = None
        for _ in range(50):
            first = {}
            t = threading.Thread(target=lambda: first.update(zip(("code", "r"),
                                                                 b.api("POST", "/api/calibration/capture", {}))))
            t.start()
            while t.is_alive() and seen is None:
                code, s = other.api("GET", "/api/calibration")
                self.assertEqual(code, 200, s)
                if s["busy"]:
                    code, r = other.api("POST", "/api/calibration/capture", {})
                    if code == 409:
                        seen = (code, r)
                    else:  # the first capture ended in between: this one ran instead
                        self.assertEqual(code, 200, r)
            t.join(timeout=120)
            self.assertFalse(t.is_alive(), "the first capture did not answer")
            self.assertEqual(first["code"], 200, first)
            if seen:
                break
        self.assertIsNotNone(seen, "never saw a capture running in 50 tries")
        code, r = seen
        self.assertEqual(code, 409, r)
        self.assertTrue(r["busy"], r)
        self.assertIn("in progress", r["error"])
        code, s = other.api("GET", "/api/calibration")
        self.assertFalse(s["busy"], s)

    def test_zz_failed_log_ins_are_held_back(self):
        # Last (the names sort it so): it leaves this peer held back.
        b = Browser(self.base)
        for _ in range(4):
            code, r, _ = b.login(self.tech[0], secrets.token_bytes(32))
            self.assertEqual(code, 403, r)
        nonce = secrets.token_bytes(32)
        code, r = b.api("POST", "/api/login/challenge", {"key_id": self.tech[0], "client_nonce": nonce.hex()})
        self.assertEqual(code, 403, r)
        self.assertIn("held back", r["error"])


class WebAccessOptionsTest(unittest.TestCase):
    def test_require_credentials_with_web_exits_2(self):
        p = subprocess.run([DEPTHCUED, "--no-config", "--listen", "tcp://127.0.0.1:0", "--discovery-port", "off",
                            "--require-credentials", "--web", "tcp://0.0.0.0:0"],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("--require-credentials", p.stderr)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
