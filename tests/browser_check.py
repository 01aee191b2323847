#!/usr/bin/env python3
"""Opens the report and the 3-D viewer in headless Chromium or Firefox and checks what a reader sees.

Usage: browser_check.py --report DIR/report.html --viewer FILE.html
                        [--chromium PATH | --firefox PATH] [--shots DIR]

Chromium is driven by the DevTools protocol over a pipe (--remote-debugging-pipe: commands on
fd 3, replies on fd 4, NUL-terminated JSON); Firefox by WebDriver BiDi, which it serves itself
on a WebSocket (--remote-debugging-port; no geckodriver), through a minimal WebSocket client
here: the Python standard library only. For each page it checks:
  * every request the page makes is for the file itself or a data: URI (nothing leaves it):
    the browser's request events (Firefox's BiDi reports no file: requests) and the page's
    own Resource Timing list; a probe request made on purpose afterwards must be seen;
  * the console gets no error or warning and no script throws;
  * every figure and the viewer's canvas render: a screenshot of each has enough pixels that
    differ from its background;
  * clicking on the time slider changes the drawn pose (pixel difference) and the readout;
    playing runs at real speed; the working and assembly modes can be chosen; dragging
    rotates the view;
  * the renderer's own drawing check (distance between each leg's sphere centre from θ, φ
    and the platform's from the pose, over every frame) is below 0.1 mm.
Screenshots are written to --shots. Exit status 1 and one line per failure when a check
fails.
"""

import argparse
import base64
import json
import os
import socket
import struct
import subprocess
import sys
import tempfile
import time
import zlib

FAILURES = []


def fail(msg):
    FAILURES.append(msg)
    print("FAIL: " + msg, flush=True)


def ok(msg):
    print("ok: " + msg, flush=True)


# ---- PNG decoding (8-bit RGB or RGBA, not interlaced: what Chromium writes) ----------------

def decode_png(data):
    """Returns (width, height, channels, rows) with rows a list of bytearrays."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, width, height, ctype = 8, b"", 0, 0, 0
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            width, height, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and ctype in (2, 6) and interlace == 0, "unsupported PNG"
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
    ch = 3 if ctype == 2 else 4
    raw = zlib.decompress(idat)
    stride = width * ch
    rows, prev, i = [], bytearray(stride), 0
    for _ in range(height):
        f = raw[i]
        line = bytearray(raw[i + 1:i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - ch] if x >= ch else 0
            b = prev[x]
            c = prev[x - ch] if x >= ch else 0
            if f == 1:
                line[x] = (line[x] + a) & 255
            elif f == 2:
                line[x] = (line[x] + b) & 255
            elif f == 3:
                line[x] = (line[x] + ((a + b) >> 1)) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[x] = (line[x] + pred) & 255
        rows.append(line)
        prev = line
    return width, height, ch, rows


def pixels(png):
    w, h, ch, rows = decode_png(png)
    return w, h, [tuple(r[x * ch:x * ch + 3]) for r in rows for x in range(w)]


def ink_fraction(png):
    """Share of pixels that differ from the most common colour, and the number of colours."""
    _, _, px = pixels(png)
    counts = {}
    for p in px:
        counts[p] = counts.get(p, 0) + 1
    background = max(counts, key=counts.get)
    ink = sum(1 for p in px if sum(abs(a - b) for a, b in zip(p, background)) > 30)
    return ink / len(px), len(counts)


def difference(png_a, png_b):
    """Share of pixels that differ between two screenshots of the same size."""
    wa, ha, a = pixels(png_a)
    wb, hb, b = pixels(png_b)
    if (wa, ha) != (wb, hb):
        return 1.0
    return sum(1 for p, q in zip(a, b) if sum(abs(x - y) for x, y in zip(p, q)) > 30) / len(a)


# ---- DevTools protocol over a pipe ----------------------------------------------------------

class Browser:
    def __init__(self, chromium, profile):
        to_r, to_w = os.pipe()
        from_r, from_w = os.pipe()
        # The child needs the read end of our commands at fd 3 and its reply pipe at fd 4.
        hi_r, hi_w = os.dup(to_r), os.dup(from_w)
        for fd in (to_r, from_w):
            os.close(fd)

        def child_fds():
            os.dup2(hi_r, 3)
            os.dup2(hi_w, 4)

        self.proc = subprocess.Popen(
            [chromium, "--headless", "--no-sandbox", "--disable-gpu",
             "--remote-debugging-pipe", "--no-first-run", "--no-default-browser-check",
             "--disable-extensions", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--hide-scrollbars",
             "--mute-audio", "--user-data-dir=" + profile, "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            preexec_fn=child_fds, close_fds=False)
        os.close(hi_r)
        os.close(hi_w)
        self.w = os.fdopen(to_w, "wb", buffering=0)
        self.r = os.fdopen(from_r, "rb", buffering=0)
        self.buf = b""
        self.next_id = 0
        self.events = []

    def _read_message(self):
        while b"\0" not in self.buf:
            chunk = self.r.read(1 << 16)
            if not chunk:
                raise RuntimeError("the browser closed the DevTools pipe")
            self.buf += chunk
        msg, self.buf = self.buf.split(b"\0", 1)
        return json.loads(msg)

    def send(self, method, params=None, session=None, timeout=60):
        self.next_id += 1
        mid = self.next_id
        msg = {"id": mid, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        self.w.write(json.dumps(msg).encode() + b"\0")
        deadline = time.time() + timeout
        while time.time() < deadline:
            m = self._read_message()
            if m.get("id") == mid:
                if "error" in m:
                    raise RuntimeError("%s: %s" % (method, m["error"]))
                return m.get("result", {})
            self.events.append(m)
        raise RuntimeError(method + ": no reply")

    def wait_event(self, method, timeout=60):
        deadline = time.time() + timeout
        for k, e in enumerate(self.events):
            if e.get("method") == method:
                return self.events.pop(k)
        while time.time() < deadline:
            m = self._read_message()
            if m.get("method") == method:
                return m
            self.events.append(m)
        raise RuntimeError("no event " + method)

    def close(self):
        try:
            self.send("Browser.close", timeout=10)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


class Page:
    def __init__(self, browser, url, width=1280, height=900):
        self.b = browser
        self.url = url
        target = browser.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        self.s = browser.send("Target.attachToTarget",
                              {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Network", "Log"):
            self.cmd(domain + ".enable")
        self.cmd("Emulation.setDeviceMetricsOverride",
                 {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False})
        self.cmd("Page.navigate", {"url": url})
        browser.wait_event("Page.loadEventFired")
        time.sleep(0.3)

    def cmd(self, method, params=None):
        return self.b.send(method, params, session=self.s)

    def eval(self, expr):
        r = self.cmd("Runtime.evaluate", {"expression": expr, "returnByValue": True,
                                          "awaitPromise": True})
        if "exceptionDetails" in r:
            raise RuntimeError("evaluate %s: %s" % (expr, r["exceptionDetails"]))
        return r["result"].get("value")

    def rect(self, selector_expr):
        """Document coordinates of an element (scrolled into view first)."""
        return self.eval(
            "(() => { const e = %s; e.scrollIntoView({block: 'center'});"
            " const r = e.getBoundingClientRect();"
            " return {x: r.left + scrollX, y: r.top + scrollY, width: r.width,"
            " height: r.height, vx: r.left, vy: r.top}; })()" % selector_expr)

    def shot(self, rect=None, path=None, scale=1):
        params = {"format": "png", "captureBeyondViewport": True}
        if rect:
            params["clip"] = {"x": rect["x"], "y": rect["y"], "width": rect["width"],
                              "height": rect["height"], "scale": scale}
        png = base64.b64decode(self.cmd("Page.captureScreenshot", params)["data"])
        if path:
            with open(path, "wb") as f:
                f.write(png)
        return png

    def mouse(self, kind, x, y, buttons=1):
        self.cmd("Input.dispatchMouseEvent",
                 {"type": kind, "x": x, "y": y, "button": "left", "buttons": buttons,
                  "clickCount": 1})

    def click(self, x, y):
        self.mouse("mousePressed", x, y)
        self.mouse("mouseReleased", x, y, 0)

    def requests_and_errors(self):
        return page_events(self.b, self.s, self.url)


# ---- WebDriver BiDi over a WebSocket (Firefox) ----------------------------------------------

class WebSocket:
    """A minimal RFC 6455 client: text frames out (masked), frames in, pings answered."""

    def __init__(self, host, port, path):
        self.sock = socket.create_connection((host, port), timeout=120)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall(("GET %s HTTP/1.1\r\nHost: %s:%d\r\nUpgrade: websocket\r\n"
                           "Connection: Upgrade\r\nSec-WebSocket-Key: %s\r\n"
                           "Sec-WebSocket-Version: 13\r\n\r\n" % (path, host, port, key)).encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise RuntimeError("the browser closed the WebSocket during the handshake")
            head += chunk
        head, self.buf = head.split(b"\r\n\r\n", 1)
        if b" 101 " not in head.split(b"\r\n", 1)[0]:
            raise RuntimeError("WebSocket handshake refused: %s" % head.split(b"\r\n", 1)[0])

    def _send_frame(self, opcode, payload):
        n = len(payload)
        if n < 126:
            header = struct.pack(">BB", 0x80 | opcode, 0x80 | n)
        elif n < 1 << 16:
            header = struct.pack(">BBH", 0x80 | opcode, 0x80 | 126, n)
        else:
            header = struct.pack(">BBQ", 0x80 | opcode, 0x80 | 127, n)
        mask = os.urandom(4)
        masked = bytes(b ^ mask[i & 3] for i, b in enumerate(payload))
        self.sock.sendall(header + mask + masked)

    def send(self, text):
        self._send_frame(0x1, text.encode())

    def _take(self, n):
        while len(self.buf) < n:
            chunk = self.sock.recv(1 << 16)
            if not chunk:
                raise RuntimeError("the browser closed the WebSocket")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def recv(self):
        message = b""
        while True:
            b0, b1 = self._take(2)
            n = b1 & 0x7F
            if n == 126:
                (n,) = struct.unpack(">H", self._take(2))
            elif n == 127:
                (n,) = struct.unpack(">Q", self._take(8))
            mask = self._take(4) if b1 & 0x80 else None
            payload = self._take(n)
            if mask:
                payload = bytes(b ^ mask[i & 3] for i, b in enumerate(payload))
            opcode = b0 & 0x0F
            if opcode == 0x9:
                self._send_frame(0xA, payload)
                continue
            if opcode == 0x8:
                raise RuntimeError("the browser closed the WebSocket")
            if opcode in (0x0, 0x1, 0x2):
                message += payload
                if b0 & 0x80:
                    return message.decode()

    def close(self):
        try:
            self._send_frame(0x8, b"")
        except OSError:
            pass
        self.sock.close()


# Preferences that keep Firefox itself quiet: no first-run pages, updates, telemetry, remote
# settings or captive-portal probes (requests a page did not make).
FIREFOX_PREFS = {
    "app.update.auto": False,
    "app.update.enabled": False,
    "browser.shell.checkDefaultBrowser": False,
    "browser.startup.homepage_override.mstone": "ignore",
    "browser.startup.page": 0,
    "browser.aboutwelcome.enabled": False,
    "browser.newtabpage.enabled": False,
    "browser.safebrowsing.malware.enabled": False,
    "browser.safebrowsing.phishing.enabled": False,
    "browser.safebrowsing.downloads.enabled": False,
    "browser.region.network.url": "",
    "browser.search.update": False,
    "datareporting.healthreport.uploadEnabled": False,
    "datareporting.policy.dataSubmissionEnabled": False,
    "toolkit.telemetry.enabled": False,
    "toolkit.telemetry.reportingpolicy.firstRun": False,
    "extensions.update.enabled": False,
    "extensions.getAddons.cache.enabled": False,
    "network.captive-portal-service.enabled": False,
    "network.connectivity-service.enabled": False,
    "network.dns.disablePrefetch": True,
    "network.prefetch-next": False,
    "services.settings.server": "data:,#remote-settings-off",
    "messaging-system.rsexperimentloader.enabled": False,
    "app.normandy.enabled": False,
    "remote.active-protocols": 1,
}


class Firefox:
    """Firefox headless, driven by WebDriver BiDi (built into Firefox: no geckodriver)."""

    def __init__(self, firefox, profile):
        with open(os.path.join(profile, "user.js"), "w") as f:
            for k, v in FIREFOX_PREFS.items():
                f.write("user_pref(%s, %s);\n" % (json.dumps(k), json.dumps(v)))
        self.log = open(os.path.join(profile, "stderr.log"), "w+")
        self.proc = subprocess.Popen(
            [firefox, "--headless", "--remote-debugging-port=0", "--profile", profile,
             "--no-remote", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=self.log)
        port, deadline = None, time.time() + 90
        while port is None and time.time() < deadline:
            time.sleep(0.2)
            self.log.seek(0)
            for line in self.log.read().splitlines():
                if "WebDriver BiDi listening on ws://" in line:
                    port = int(line.rsplit(":", 1)[1].strip("/ "))
            if self.proc.poll() is not None:
                break
        if port is None:
            self.proc.kill()
            raise RuntimeError("firefox did not open its WebDriver BiDi port")
        self.ws = WebSocket("127.0.0.1", port, "/session")
        self.next_id = 0
        self.events = []
        self.caps = self.send("session.new", {"capabilities": {}})["capabilities"]

    def send(self, method, params=None, timeout=120):
        self.next_id += 1
        mid = self.next_id
        self.ws.send(json.dumps({"id": mid, "method": method, "params": params or {}}))
        deadline = time.time() + timeout
        while time.time() < deadline:
            m = json.loads(self.ws.recv())
            if m.get("id") == mid:
                if m.get("type") == "error":
                    raise RuntimeError("%s: %s: %s" % (method, m.get("error"), m.get("message")))
                return m.get("result", {})
            if m.get("type") == "event":
                self.events.append(m)
        raise RuntimeError(method + ": no reply")

    def close(self):
        try:
            self.send("browser.close", timeout=10)
        except Exception:
            pass
        self.ws.close()
        try:
            self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()


class FirefoxPage:
    """The same operations as `Page`, over WebDriver BiDi."""

    def __init__(self, browser, url, width=1280, height=900):
        self.b = browser
        self.url = url
        self.width, self.height = width, height
        self.s = browser.send("browsingContext.create", {"type": "tab"})["context"]
        browser.send("session.subscribe",
                     {"events": ["log.entryAdded", "network.beforeRequestSent"],
                      "contexts": [self.s]})
        browser.send("browsingContext.setViewport",
                     {"context": self.s, "viewport": {"width": width, "height": height},
                      "devicePixelRatio": 1})
        browser.send("browsingContext.navigate",
                     {"context": self.s, "url": url, "wait": "complete"})
        time.sleep(0.3)

    def eval(self, expr):
        r = self.b.send("script.evaluate", {
            "expression": "(async () => JSON.stringify(await (%s)))()" % expr,
            "target": {"context": self.s}, "awaitPromise": True, "resultOwnership": "none"})
        if r.get("type") != "success":
            raise RuntimeError("evaluate %s: %s" % (expr, r.get("exceptionDetails")))
        value = r["result"]
        return json.loads(value["value"]) if value.get("type") == "string" else None

    def rect(self, selector_expr):
        return Page.rect(self, selector_expr)

    def set_scale(self, scale):
        self.b.send("browsingContext.setViewport",
                    {"context": self.s, "viewport": {"width": self.width, "height": self.height},
                     "devicePixelRatio": scale})

    def shot(self, rect=None, path=None, scale=1):
        params = {"context": self.s, "origin": "document"}
        if rect:
            params["clip"] = {"type": "box", "x": rect["x"], "y": rect["y"],
                              "width": rect["width"], "height": rect["height"]}
        # BiDi screenshots have no scale: render at that device pixel ratio instead.
        if scale != 1:
            self.set_scale(scale)
        png = base64.b64decode(self.b.send("browsingContext.captureScreenshot", params)["data"])
        if scale != 1:
            self.set_scale(1)
        if path:
            with open(path, "wb") as f:
                f.write(png)
        return png

    def mouse(self, kind, x, y, buttons=1):
        x, y = int(round(x)), int(round(y))
        steps = [{"type": "pointerMove", "x": x, "y": y, "duration": 0}]
        if kind == "mousePressed":
            steps.append({"type": "pointerDown", "button": 0})
        elif kind == "mouseReleased":
            steps.append({"type": "pointerUp", "button": 0})
        self.b.send("input.performActions", {"context": self.s, "actions": [
            {"type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"},
             "actions": steps}]})

    def click(self, x, y):
        self.mouse("mousePressed", x, y)
        self.mouse("mouseReleased", x, y, 0)

    def requests_and_errors(self):
        requests, errors = [], []
        for e in self.b.events:
            m, p = e.get("method"), e.get("params", {})
            context = p.get("context", p.get("source", {}).get("context"))
            if context != self.s:
                continue
            if m == "network.beforeRequestSent":
                requests.append(p["request"]["url"])
            elif m == "log.entryAdded" and p.get("level") in ("error", "warn"):
                errors.append("%s %s: %s" % (p.get("type"), p.get("level"), p.get("text")))
        return requests, errors


def page_events(browser, session, page_url):
    """The recorded events of one Chromium page: its requests and its console errors."""
    requests, errors = [], []
    for e in browser.events:
        if e.get("sessionId") != session:
            continue
        m, p = e.get("method"), e.get("params", {})
        if m == "Network.requestWillBeSent":
            requests.append(p["request"]["url"])
        elif m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "warning", "assert"):
            errors.append("console.%s: %s" % (p["type"], " ".join(
                str(a.get("value", a.get("description", ""))) for a in p.get("args", []))))
        elif m == "Runtime.exceptionThrown":
            d = p["exceptionDetails"]
            errors.append("exception: %s" % d.get("exception", {}).get("description", d.get("text")))
        elif m == "Log.entryAdded" and p["entry"]["level"] in ("error", "warning"):
            errors.append("log %s: %s" % (p["entry"]["level"], p["entry"]["text"]))
    return requests, errors


def check_viewer(page, name, shots):
    """The canvas renders, the slider, play, mode choice and rotation change it."""
    v = "document.getElementById('rrs3-viewer')"
    canvas = page.rect(v + ".querySelector('canvas')")
    png0 = page.shot(canvas, os.path.join(shots, name + "_viewer_start.png"))
    ink, colours = ink_fraction(png0)
    if ink > 0.02 and colours > 8:
        ok("%s: the viewer's canvas renders (%.1f %% ink, %d colours)" % (name, 100 * ink, colours))
    else:
        fail("%s: the viewer's canvas looks blank (%.2f %% ink, %d colours)"
             % (name, 100 * ink, colours))
    closure = page.eval("window.rrs3Viewer.closureError()")
    if closure is not None and closure < 1e-4:
        ok("%s: drawn legs close on the platform within %.1e m over every frame" % (name, closure))
    else:
        fail("%s: drawn legs miss the platform by %s m" % (name, closure))
    readout = lambda: page.eval(v + ".querySelector('pre.readout').textContent")
    value = lambda: int(page.eval(v + ".querySelector('input.time').value"))
    text0, k0 = readout(), value()
    # Click on the slider at 60 % of its length.
    canvas = page.rect(v + ".querySelector('canvas')")
    s = page.rect(v + ".querySelector('input.time')")
    page.click(s["vx"] + 0.6 * s["width"], s["vy"] + s["height"] / 2)
    time.sleep(0.2)
    png1 = page.shot(canvas, os.path.join(shots, name + "_viewer_slider.png"))
    text1, k1 = readout(), value()
    frames = page.eval("window.rrs3Viewer.frames")
    d = difference(png0, png1)
    if k1 != k0 and abs(k1 / (frames - 1) - 0.6) < 0.05:
        ok("%s: the slider click moved to frame %d of %d" % (name, k1 + 1, frames))
    else:
        fail("%s: the slider click gave frame %d (from %d) of %d" % (name, k1, k0, frames))
    if d > 0.002:
        ok("%s: moving the slider changes the drawing (%.2f %% of pixels)" % (name, 100 * d))
    else:
        fail("%s: moving the slider left the drawing unchanged (%.3f %%)" % (name, 100 * d))
    if text1 != text0 and "t = " in text1 and "theta = " in text1 and "tau = " in text1:
        ok("%s: the readout follows the slider" % name)
    else:
        fail("%s: the readout did not change with the slider:\n%s" % (name, text1))
    # Play at real speed for about a second.
    t_of = lambda text: float(text.split("t = ", 1)[1].split(" ", 1)[0])
    t1 = t_of(text1)
    page.eval(v + ".querySelector('button.play').click()")
    wall0 = time.time()
    time.sleep(1.0)
    t2 = t_of(readout())
    wall = time.time() - wall0
    page.eval(v + ".querySelector('button.play').click()")
    advanced = t2 - t1
    if 0.4 <= advanced <= wall + 0.05:
        ok("%s: play advanced %.2f s of motion in %.2f s of wall time" % (name, advanced, wall))
    else:
        fail("%s: play advanced %.2f s of motion in %.2f s of wall time" % (name, advanced, wall))
    # The working modes and the assembly modes.
    for set_name, index, needle in (("working", 7, "mode iii"), ("assembly", 1, "#2")):
        page.eval("(() => { const s = %s.querySelector('select.set'); s.value = '%s';"
                  " s.dispatchEvent(new Event('change')); })()" % (v, set_name))
        a = page.shot(canvas)
        page.eval("(() => { const s = %s.querySelector('select.member'); s.value = '%d';"
                  " s.dispatchEvent(new Event('change')); })()" % (v, index))
        b = page.shot(canvas, os.path.join(shots, "%s_viewer_%s.png" % (name, set_name)))
        text = readout()
        d = difference(a, b)
        if needle in text and d > 0.002:
            ok("%s: %s modes switchable (%.2f %% of pixels change; '%s')"
               % (name, set_name, 100 * d, text.splitlines()[0]))
        else:
            fail("%s: %s modes: readout '%s', %.3f %% of pixels changed"
                 % (name, set_name, text.splitlines()[0], 100 * d))
    # Drag to rotate.
    canvas = page.rect(v + ".querySelector('canvas')")
    cx, cy = canvas["vx"] + canvas["width"] / 2, canvas["vy"] + canvas["height"] / 2
    a = page.shot(canvas)
    page.mouse("mousePressed", cx, cy)
    for k in range(1, 6):
        page.mouse("mouseMoved", cx + 30 * k, cy + 6 * k)
    page.mouse("mouseReleased", cx + 150, cy + 30, 0)
    b = page.shot(canvas, os.path.join(shots, name + "_viewer_rotated.png"))
    d = difference(a, b)
    if d > 0.005:
        ok("%s: dragging rotates the view (%.2f %% of pixels change)" % (name, 100 * d))
    else:
        fail("%s: dragging left the view unchanged (%.3f %%)" % (name, 100 * d))


def check_page(browser, path, name, shots, figures_expected):
    url = "file://" + os.path.abspath(path)
    page = (FirefoxPage if isinstance(browser, Firefox) else Page)(browser, url)
    page.shot(None, os.path.join(shots, name + "_full.png"))
    # Figures: every <figure> holds an SVG or an image that renders.
    n = page.eval("document.querySelectorAll('figure').length")
    if n < figures_expected:
        fail("%s: %d figures, expected at least %d" % (name, n, figures_expected))
    blank = []
    for k in range(n):
        r = page.rect("document.querySelectorAll('figure')[%d].querySelector('svg, img')" % k)
        if r["width"] < 50 or r["height"] < 50:
            blank.append("figure %d is %dx%d px" % (k + 1, r["width"], r["height"]))
            continue
        png = page.shot(r, os.path.join(shots, "%s_figure_%02d.png" % (name, k + 1)), 0.5)
        ink, colours = ink_fraction(png)
        if ink < 0.01 or colours < 4:
            blank.append("figure %d looks blank (%.2f %% ink)" % (k + 1, 100 * ink))
    if n:
        if blank:
            fail("%s: %s" % (name, "; ".join(blank)))
        else:
            ok("%s: all %d figures render" % (name, n))
    check_viewer(page, name, shots)
    requests, errors = page.requests_and_errors()
    outside = [u for u in requests if u != url and not u.startswith("data:")]
    if outside:
        fail("%s: requests leave the file: %s" % (name, ", ".join(outside[:5])))
    else:
        kinds = sorted(set("the file" if u == url else u.split(",", 1)[0][:30] for u in requests))
        ok("%s: %d request(s) (%s), none leaves the file"
           % (name, len(requests), ", ".join(kinds) or "none"))
    # What the page itself lists as loaded (the Resource Timing entries: Firefox's WebDriver
    # BiDi reports no file: requests, this does).
    loaded = page.eval("performance.getEntriesByType('resource').map(e => e.name)") or []
    outside = [u for u in loaded if u != url and not u.startswith("data:")]
    if outside:
        fail("%s: the page loaded other resources: %s" % (name, ", ".join(outside[:5])))
    else:
        ok("%s: the page's resource timing lists %d load(s), none outside the file"
           % (name, len(loaded)))
    # The request monitor is live: a request made on purpose (after the checks above, to a
    # closed local port; not a port browsers ban, such as 9) is seen.
    with socket.socket() as probe_socket:
        probe_socket.bind(("127.0.0.1", 0))
        probe = "http://127.0.0.1:%d/rrs3-request-probe" % probe_socket.getsockname()[1]
    page.eval("fetch('%s').then(() => 0, () => 0)" % probe)
    time.sleep(0.5)
    page.eval("0")  # reads the events that arrived meanwhile
    if any(u.startswith(probe) for u in page.requests_and_errors()[0]):
        ok("%s: the request monitor sees a probe request" % name)
    else:
        fail("%s: the request monitor missed a probe request to %s" % (name, probe))
    if errors:
        fail("%s: console: %s" % (name, " | ".join(errors[:5])))
    else:
        ok("%s: no console error or warning" % name)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--report", required=True)
    ap.add_argument("--viewer", required=True)
    ap.add_argument("--chromium", default="chromium")
    ap.add_argument("--firefox", help="drive this Firefox (WebDriver BiDi) instead of Chromium")
    ap.add_argument("--shots", default="out/browser")
    a = ap.parse_args()
    os.makedirs(a.shots, exist_ok=True)
    with tempfile.TemporaryDirectory() as profile:
        if a.firefox:
            browser = Firefox(a.firefox, profile)
        else:
            browser = Browser(a.chromium, profile)
        try:
            if a.firefox:
                ok("browser %s %s" % (browser.caps.get("browserName"),
                                      browser.caps.get("browserVersion")))
            else:
                ok("browser %s" % browser.send("Browser.getVersion").get("product"))
            check_page(browser, a.viewer, "viewer", a.shots, 0)
            check_page(browser, a.report, "report", a.shots, 9)
        finally:
            browser.close()
    if FAILURES:
        print("browser check: %d failure(s); screenshots in %s" % (len(FAILURES), a.shots))
        return 1
    print("browser check passed; screenshots in %s" % a.shots)
    return 0


if __name__ == "__main__":
    sys.exit(main())
