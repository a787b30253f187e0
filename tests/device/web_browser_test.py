#!/usr/bin/env python3
"""The set-up page in a real browser: Debian's headless Chromium, driven by
chromedriver through python3-selenium, against the real depthcued --web.

Checks that the live image updates (two screenshots of it differ), that the
focus control changes focus.distance_m as depthcue-ctl sees it, that a click on
the near road focuses near, and that an invalid value shows the field's error
next to the control while nothing changes. Writes the page's screenshot to
SCREENSHOT (docs/images/setup_page.png is one).

With WIZARD_SCREENSHOT: on a network address (its peers must log in), the page's
script logs in with an installer's credential (its SHA-256/HMAC against the
device's), then the calibration wizard captures views of the synthetic rig's
chessboard and calibrates; its screenshot goes to WIZARD_SCREENSHOT
(docs/images/calibration_wizard.png is one).

usage: web_browser_test.py DEPTHCUED DEPTHCUE_CTL CHROMEDRIVER SCREENSHOT [WIZARD_SCREENSHOT]
"""
import os
import subprocess
import sys
import tempfile
import time
import unittest

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.remote.remote_connection import RemoteConnection
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys

from web_common import wait_for_file  # this folder: the script's own, first on sys.path

DEPTHCUED, CTL, CHROMEDRIVER, SCREENSHOT = sys.argv[1:5]
WIZARD_SCREENSHOT = sys.argv[5] if len(sys.argv) > 5 else ""


def wait(predicate, seconds=30, what="the condition"):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError("timed out waiting for " + what)


# Every command to chromedriver (starting Chromium among them) answers within this, or
# the test fails saying which: Selenium 4.8 waits without a bound by default, and a
# Chromium that never came up held the test until CTest's timeout, with nothing said.
RemoteConnection.set_timeout(120)


def open_browser(tmp, url):
    """Headless Chromium (its profile in tmp) showing url."""
    options = webdriver.ChromeOptions()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--window-size=1400,1000", "--user-data-dir=" + os.path.join(tmp, "profile")):
        options.add_argument(a)
    print("browser: starting Chromium for %s" % url, file=sys.stderr, flush=True)
    browser = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    browser.set_page_load_timeout(60)
    browser.get(url)
    print("browser: the page has loaded", file=sys.stderr, flush=True)
    return browser


class BrowserTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="depthcue-browser-")
        ready = os.path.join(cls.tmp, "ready.json")
        cls.proc = subprocess.Popen(
            [DEPTHCUED, "--source", "synthetic", "--size", "320x240", "--fps", "15", "--stereo", "none",
             "--backend", "cpu", "--frame-deadline-ms", "0", "--listen", "tcp://127.0.0.1:0", "--web",
             "tcp://127.0.0.1:0", "--discovery-port", "off", "--no-config", "--ready-file", ready,
             "--log-level", "warn"])
        info = wait_for_file(ready, cls.proc)
        cls.url, cls.control_uri = info["web_url"], info["control_uri"]
        cls.browser = open_browser(cls.tmp, cls.url)
        # The controls are built from the schema once the page has loaded.
        wait(lambda: cls.browser.find_elements(By.CSS_SELECTOR, "input[data-path='focus.distance_m']"), 30,
             "the focus control")

    @classmethod
    def tearDownClass(cls):
        cls.browser.quit()
        cls.proc.terminate()
        if cls.proc.wait(timeout=30) != 0:
            raise RuntimeError("depthcued did not stop cleanly")

    def ctl_get(self, path):
        return subprocess.run([CTL, "--device", self.control_uri, "get", path], check=True, capture_output=True,
                              text=True, timeout=30).stdout.strip()

    def control(self, path):
        return self.browser.find_element(By.CSS_SELECTOR, "input[data-path='%s']" % path)

    def type_into(self, path, text):
        box = self.control(path)
        box.click()
        box.send_keys(Keys.CONTROL, "a")
        box.send_keys(text + Keys.TAB)  # the change event

    def test_1_live_image_updates(self):
        img = self.browser.find_element(By.ID, "enhanced")
        wait(lambda: self.browser.execute_script("return arguments[0].naturalWidth", img) > 0, 30, "a picture")
        first = img.screenshot_as_png
        wait(lambda: img.screenshot_as_png != first, 30, "the picture to change")
        wait(lambda: self.browser.execute_script("return document.getElementById('legend').dataset.drawn"), 30,
             "the disparity legend")
        self.browser.save_screenshot(SCREENSHOT)

    def test_2_focus_control_changes_the_device(self):
        self.type_into("focus.mode", "distance")
        self.type_into("focus.distance_m", "3.5")
        wait(lambda: self.ctl_get("focus.distance_m") == "3.5", 30, "focus.distance_m = 3.5 on the device")

    def test_3_invalid_value_shows_the_error_and_changes_nothing(self):
        self.type_into("focus.distance_m", "4")
        wait(lambda: self.ctl_get("focus.distance_m") == "4", 30, "focus.distance_m = 4")
        self.type_into("focus.distance_m", "-1")
        row = self.control("focus.distance_m").find_element(By.XPATH, "./ancestor::tr")
        message = wait(lambda: row.find_elements(By.TAG_NAME, "td")[3].text, 30, "the refusal next to the control")
        self.assertIn("focus.distance_m", message)
        self.assertIn("out of range", message)
        self.assertEqual(self.ctl_get("focus.distance_m"), "4")
        wait(lambda: self.control("focus.distance_m").get_attribute("value") == "4", 30, "the control put back")

    def test_4_click_on_the_near_road_focuses_near(self):
        img = self.browser.find_element(By.ID, "enhanced")
        h = img.size["height"]
        # Selenium 4 offsets are from the element's centre: 47 % of the height down is the road below the camera.
        ActionChains(self.browser).move_to_element_with_offset(img, 0, int(h * 0.47)).click().perform()
        wait(lambda: self.ctl_get("focus.mode") == "disparity", 30, "focus mode disparity")
        message = wait(lambda: self.browser.find_element(By.ID, "focusmsg").text, 30, "the focus message")
        metres = float(message.split("(")[1].split(" m")[0])
        self.assertLess(metres, 10, message)
        self.assertGreater(float(self.ctl_get("focus.disparity_px")), 5)


@unittest.skipUnless(WIZARD_SCREENSHOT, "no WIZARD_SCREENSHOT given")
class WizardBrowserTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="depthcue-wizard-")
        store = os.path.join(cls.tmp, "credentials")
        cred = os.path.join(cls.tmp, "tech.cred")
        subprocess.run([CTL, "credentials", "create", "--role", "installer", "--key-id", "tech", "--store", store,
                        "--out", cred], check=True, capture_output=True, timeout=30)
        with open(cred) as f:
            cls.credential = [l for l in f.read().splitlines() if l.strip() and not l.startswith("#")][0]
        ready = os.path.join(cls.tmp, "ready.json")
        cls.proc = subprocess.Popen(
            [DEPTHCUED, "--source", "synthetic", "--unrectified", "--calibration-board", "--size", "640x360",
             "--fps", "30", "--stereo", "none", "--backend", "cpu", "--frame-deadline-ms", "0",
             "--listen", "tcp://127.0.0.1:0", "--web", "tcp://0.0.0.0:0", "--credentials-file", store,
             "--discovery-port", "off", "--no-config", "--ready-file", ready, "--log-level", "warn"])
        info = wait_for_file(ready, cls.proc)
        cls.url = "http://127.0.0.1:" + info["web_url"].rstrip("/").rsplit(":", 1)[1] + "/"
        cls.control_uri = info["control_uri"]
        cls.browser = open_browser(cls.tmp, cls.url)

    @classmethod
    def tearDownClass(cls):
        cls.browser.quit()
        cls.proc.terminate()
        if cls.proc.wait(timeout=30) != 0:
            raise RuntimeError("depthcued did not stop cleanly")

    def test_log_in_then_calibrate(self):
        b = self.browser
        wait(lambda: "not logged in" in b.find_element(By.ID, "whoami").text, 30, "the log-in prompt")
        b.find_element(By.ID, "credline").send_keys(self.credential)
        b.find_element(By.ID, "login").click()
        wait(lambda: "logged in as tech (installer)" in b.find_element(By.ID, "loginmsg").text, 30,
             "the page's log-in (its HMAC matches the device's)")
        wait(lambda: b.find_elements(By.CSS_SELECTOR, "input[data-path='focus.distance_m']"), 30, "the controls")
        views = b.find_element(By.ID, "cal_views")
        views.send_keys(Keys.CONTROL, "a")
        views.send_keys("6")
        b.find_element(By.ID, "cal_start").click()
        wait(lambda: "views 0 of 6" in b.find_element(By.ID, "calstate").text, 30, "the wizard started")
        b.find_element(By.ID, "cal_auto").click()
        wait(lambda: "views 6 of 6" in b.find_element(By.ID, "calstate").text, 240, "six views accepted")
        b.find_element(By.ID, "cal_run").click()
        state = wait(lambda: "Calibrated" in b.find_element(By.ID, "calstate").text and
                     b.find_element(By.ID, "calstate").text, 60, "the calibration")
        self.assertIn("rectified epipolar error", state)
        wait(lambda: b.execute_script("return document.getElementById('cal_view').naturalWidth") > 0, 30,
             "the last view")
        b.execute_script("[...document.querySelectorAll('h2')].find(h => h.textContent === 'Calibration')"
                         ".scrollIntoView()")
        b.save_screenshot(WIZARD_SCREENSHOT)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
