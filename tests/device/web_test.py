#!/usr/bin/env python3
"""The set-up page of depthcued (docs/SETUP_PAGE.md), over real HTTP.

Starts the real depthcued with --web on loopback (synthetic camera) and checks
the page, the MJPEG streams, the JSON API as depthcue-ctl sees its effects, the
refusals, click-to-focus, hostile requests and a reader that stops reading.

usage: web_test.py DEPTHCUED DEPTHCUE_CTL
"""
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.error
import urllib.request

from web_common import wait_for_file  # this folder: the script's own, first on sys.path

DEPTHCUED, CTL = sys.argv[1], sys.argv[2]


def read_jpegs(url, count, timeout=30):
    """The first `count` JPEG parts of an MJPEG stream."""
    frames = []
    with urllib.request.urlopen(url, timeout=timeout) as r:
        ctype = r.headers["Content-Type"]
        assert ctype.startswith("multipart/x-mixed-replace"), ctype
        boundary = ctype.split("boundary=")[1].encode()
        buf = b""
        while len(frames) < count:
            chunk = r.read1(65536) if hasattr(r, "read1") else r.read(4096)
            if not chunk:
                break
            buf += chunk
            while True:
                start = buf.find(b"--" + boundary + b"\r\n")
                if start < 0:
                    break
                head_end = buf.find(b"\r\n\r\n", start)
                if head_end < 0:
                    break
                headers = buf[start:head_end].decode("latin-1").split("\r\n")
                length = [int(h.split(":")[1]) for h in headers if h.lower().startswith("content-length:")][0]
                body_start = head_end + 4
                if len(buf) < body_start + length:
                    break
                frames.append(buf[body_start:body_start + length])
                buf = buf[body_start + length:]
    return frames


class WebTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="depthcue-web-")
        ready = os.path.join(cls.tmp, "ready.json")
        cls.proc = subprocess.Popen(
            [DEPTHCUED, "--source", "synthetic", "--size", "320x240", "--fps", "15", "--stereo", "none",
             "--backend", "cpu", "--frame-deadline-ms", "0", "--listen", "tcp://127.0.0.1:0", "--web", "tcp://127.0.0.1:0",
             "--discovery-port", "off", "--config-dir", os.path.join(cls.tmp, "config"), "--ready-file", ready,
             "--log-level", "warn"])
        # No frame deadline: on a loaded machine a frame past it goes out plain, without
        # the disparity that the false-colour view and click-to-focus need.
        info = wait_for_file(ready, cls.proc)
        cls.base = info["web_url"].rstrip("/")
        cls.control = info["control_uri"]

    @classmethod
    def tearDownClass(cls):
        cls.proc.terminate()
        rc = cls.proc.wait(timeout=30)
        if rc != 0:
            raise RuntimeError("depthcued ended with %d" % rc)

    def ctl_get(self, path):
        out = subprocess.run([CTL, "--device", self.control, "get", path], check=True, capture_output=True,
                             text=True, timeout=30).stdout
        return out.strip()

    def request(self, method, path, body=None, raw=None):
        data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
        req = urllib.request.Request(self.base + path, data=data, method=method,
                                     headers={"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=30) as r:
                return r.status, r.read()
        except urllib.error.HTTPError as e:
            return e.code, e.read()

    def api(self, method, path, body=None, raw=None):
        code, data = self.request(method, path, body, raw)
        return code, json.loads(data)

    def test_page_loads(self):
        code, data = self.request("GET", "/")
        self.assertEqual(code, 200)
        page = data.decode()
        self.assertIn("depthcue set-up", page)
        self.assertIn("/stream/enhanced.mjpg", page)
        self.assertIn("/api/focus_at", page)

    def test_mjpeg_streams_deliver_distinct_jpegs(self):
        frames = read_jpegs(self.base + "/stream/enhanced.mjpg", 4)
        self.assertEqual(len(frames), 4)
        for f in frames:
            self.assertTrue(f.startswith(b"\xff\xd8") and f.endswith(b"\xff\xd9"), "not a whole JPEG")
        self.assertGreater(len(set(frames)), 1, "the stream repeats one picture")
        for name in ("raw", "disparity"):
            frames = read_jpegs(self.base + "/stream/%s.mjpg" % name, 2)
            self.assertEqual(len(frames), 2, name)
            self.assertTrue(frames[0].startswith(b"\xff\xd8"), name)

    def test_set_is_seen_by_ctl(self):
        code, r = self.api("POST", "/api/set", {"focus.mode": "distance", "focus.distance_m": 4.5})
        self.assertEqual(code, 200, r)
        self.assertTrue(r["ok"])
        self.assertEqual(float(self.ctl_get("focus.distance_m")), 4.5)
        code, r = self.api("GET", "/api/config?path=focus.distance_m")
        self.assertEqual(r["value"], 4.5)

    def test_invalid_value_names_the_field_and_changes_nothing(self):
        self.assertEqual(self.api("POST", "/api/set", {"focus.distance_m": 6.0})[0], 200)
        _, before = self.api("GET", "/api/config")
        code, r = self.api("POST", "/api/set", {"focus.distance_m": -2})
        self.assertEqual(code, 400, r)
        self.assertFalse(r["ok"])
        self.assertEqual(r["field"], "focus.distance_m")
        self.assertIn("focus.distance_m", r["error"])
        # One bad value refuses the whole update: the good one beside it is not applied.
        code, r = self.api("POST", "/api/set", {"focus.distance_m": 3.0, "no.such_field": 1})
        self.assertEqual(code, 400, r)
        self.assertEqual(r.get("field"), "no.such_field")
        _, after = self.api("GET", "/api/config")
        self.assertEqual(after["generation"], before["generation"])
        self.assertEqual(after["config"], before["config"])
        self.assertEqual(float(self.ctl_get("focus.distance_m")), 6.0)

    def test_schema_has_units(self):
        code, r = self.api("GET", "/api/schema")
        self.assertEqual(code, 200)
        fields = {f["path"]: f for f in r["fields"]}
        self.assertEqual(fields["focus.distance_m"]["unit"], "m")
        self.assertEqual(fields["focus.distance_m"]["type"], "number")
        # The range is the validation's own (its refusal text states the same).
        self.assertEqual(fields["focus.distance_m"]["range"], "(0, 10000]")
        self.assertEqual(fields["focus.roi.x"]["range"], "[0, 1]")

    def test_click_to_focus_near(self):
        # The road at the bottom of the picture is near; the middle (the end of the street) far.
        code, near = self.api("POST", "/api/focus_at", {"x": 0.5, "y": 0.97})
        self.assertEqual(code, 200, near)
        self.assertEqual(self.ctl_get("focus.mode"), "disparity")
        self.assertAlmostEqual(float(self.ctl_get("focus.disparity_px")), near["disparity_px"], places=3)
        # The road just below the camera is a few metres away (the ground truth of the synthetic street).
        self.assertLess(near["distance_m"], 10)
        code, scale = self.api("GET", "/api/disparity_scale")
        self.assertEqual(code, 200, scale)
        self.assertGreater(scale["top_px"], 0)
        self.assertGreater(scale["focal_baseline_px_m"], 0)
        code, far = self.api("POST", "/api/focus_at", {"x": 0.5, "y": 0.5})
        if code == 200:
            self.assertGreater(near["disparity_px"], 2 * far["disparity_px"])
        else:
            self.assertEqual(code, 422, far)  # the sky: no depth
        code, r = self.api("POST", "/api/focus_at", {"x": 1.5, "y": 0.5})
        self.assertEqual(code, 400)
        self.assertEqual(r["field"], "x")

    def test_statistics(self):
        code, r = self.api("GET", "/api/stats")
        self.assertEqual(code, 200)
        st = r["statistics"]
        self.assertIn("processed_fps", st)
        self.assertTrue(any("mean_ms" in s for s in st.get("stages", [])), st)

    def test_config_download_upload(self):
        self.assertEqual(self.api("POST", "/api/set", {"focus.distance_m": 7.0})[0], 200)
        code, data = self.request("GET", "/api/config/download")
        self.assertEqual(code, 200)
        saved = data
        self.assertEqual(self.api("POST", "/api/set", {"focus.distance_m": 9.0})[0], 200)
        code, r = self.api("POST", "/api/config/upload", raw=saved)
        self.assertEqual(code, 200, r)
        self.assertEqual(float(self.ctl_get("focus.distance_m")), 7.0)
        code, r = self.api("POST", "/api/config/upload", raw=b"{not json")
        self.assertEqual(code, 400, r)
        self.assertEqual(float(self.ctl_get("focus.distance_m")), 7.0)

    def test_save_and_reset(self):
        self.assertEqual(self.api("POST", "/api/set", {"focus.distance_m": 8.0})[0], 200)
        code, r = self.api("POST", "/api/save")
        self.assertEqual(code, 200, r)
        code, r = self.api("POST", "/api/reset")
        self.assertEqual(code, 200, r)
        self.assertNotEqual(float(self.ctl_get("focus.distance_m")), 8.0)

    def test_hostile_requests_are_refused_without_harm(self):
        _, before = self.api("GET", "/api/config")
        code, _ = self.request("POST", "/api/set", raw=b"{" + b" " * (2 * 1024 * 1024) + b"}")
        self.assertEqual(code, 413)
        for raw in (b"{", b"[1,2]", b"\"x\"", b"{}", b"{\"focus.distance_m\": {\"a\": 1}}", b"\xff\xfe"):
            code, r = self.api("POST", "/api/set", raw=raw)
            self.assertEqual(code, 400, raw)
            self.assertFalse(r["ok"])
        self.assertEqual(self.request("GET", "/../../etc/passwd")[0], 404)
        self.assertEqual(self.request("GET", "/api/nothing")[0], 404)
        # Garbage on the socket, a header without end, a truncated body.
        host, port = self.base[len("http://"):].rsplit(":", 1)
        for junk in (b"\x00\x01\x02 garbage\r\n\r\n", b"GET / HTTP/1.1\r\nX: " + b"a" * 100000 + b"\r\n\r\n",
                     b"POST /api/set HTTP/1.1\r\nHost: x\r\nContent-Length: 100\r\n\r\n{\"focus"):
            s = socket.create_connection((host, int(port)), timeout=10)
            try:
                s.sendall(junk)
                s.shutdown(socket.SHUT_WR)
                s.recv(4096)
            except OSError:
                pass
            s.close()
        _, after = self.api("GET", "/api/config")
        self.assertEqual(after["config"], before["config"])
        self.assertEqual(self.request("GET", "/")[0], 200)

    def raw_request(self, text):
        """Sends one request as bytes; the status code of the answer."""
        host, port = self.base[len("http://"):].rsplit(":", 1)
        with socket.create_connection((host, int(port)), timeout=30) as s:
            s.sendall(text.replace(b"PORT", port.encode()))
            answer = b""
            while b"\r\n" not in answer:
                chunk = s.recv(4096)
                if not chunk:
                    break
                answer += chunk
        return int(answer.split(b" ")[1])

    def test_cross_site_requests_are_refused(self):
        self.assertEqual(self.api("POST", "/api/set", {"focus.distance_m": 6.5})[0], 200)
        body = b'{"focus.distance_m": 2}'
        length = str(len(body)).encode()
        # Another site's page (its Origin), a plain form's content type, a rebound DNS name.
        self.assertEqual(self.raw_request(b"POST /api/set HTTP/1.1\r\nHost: 127.0.0.1:PORT\r\nOrigin: http://evil.example"
                                          b"\r\nContent-Type: application/json\r\nContent-Length: " + length +
                                          b"\r\n\r\n" + body), 403)
        self.assertEqual(self.raw_request(b"POST /api/set HTTP/1.1\r\nHost: 127.0.0.1:PORT\r\n"
                                          b"Content-Type: text/plain\r\nContent-Length: " + length +
                                          b"\r\n\r\n" + body), 415)
        self.assertEqual(self.raw_request(b"POST /api/set HTTP/1.1\r\nHost: evil.example:PORT\r\n"
                                          b"Content-Type: application/json\r\nContent-Length: " + length +
                                          b"\r\n\r\n" + body), 403)
        self.assertEqual(self.raw_request(b"GET /api/config HTTP/1.1\r\nHost: evil.example\r\n\r\n"), 403)
        self.assertEqual(float(self.ctl_get("focus.distance_m")), 6.5)
        # The page's own origin is let through.
        self.assertEqual(self.raw_request(b"POST /api/set HTTP/1.1\r\nHost: 127.0.0.1:PORT\r\nOrigin: http://127.0.0.1:PORT"
                                          b"\r\nContent-Type: application/json\r\nContent-Length: " + length +
                                          b"\r\n\r\n" + body), 200)
        self.assertEqual(float(self.ctl_get("focus.distance_m")), 2.0)

    def test_slow_mjpeg_reader_does_not_stall_the_device(self):
        host, port = self.base[len("http://"):].rsplit(":", 1)
        slow = socket.socket()
        slow.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        slow.connect((host, int(port)))
        slow.sendall(b"GET /stream/enhanced.mjpg HTTP/1.1\r\nHost: x\r\n\r\n")
        try:
            # The device goes on processing while the slow reader reads nothing (its
            # socket buffers fill within a few frames).
            def processed():
                return int(self.api("GET", "/api/stats")[1]["statistics"]["frames_processed"])
            start, now = processed(), processed()
            end = time.monotonic() + 60
            while now < start + 20 and time.monotonic() < end:
                time.sleep(0.2)
                now = processed()
            self.assertGreaterEqual(now, start + 20)
            frames = read_jpegs(self.base + "/stream/enhanced.mjpg", 3)
            self.assertEqual(len(frames), 3)
            self.assertGreater(len(set(frames)), 1)
            code, r = self.api("POST", "/api/set", {"focus.distance_m": 5.5})
            self.assertEqual(code, 200, r)
        finally:
            slow.close()


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
