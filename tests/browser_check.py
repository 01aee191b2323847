#!/usr/bin/env python3
"""Opens the report and the 3-D viewer in headless Chromium and checks what a reader sees.

Usage: browser_check.py --report DIR/report.html --viewer FILE.html [--chromium PATH]
                        [--shots DIR]

Talks the DevTools protocol over a pipe (--remote-debugging-pipe: commands on fd 3, replies on
fd 4, NUL-terminated JSON), with the Python standard library only. For each page it checks:
  * every request the page makes is for the file itself or a data: URI (nothing leaves it);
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


def page_events(browser, session, page_url):
    """Checks the recorded events of one page: requests and console."""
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
    outside = [u for u in requests if u != page_url and not u.startswith("data:")]
    return requests, outside, errors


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
    page = Page(browser, url)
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
    requests, outside, errors = page_events(browser, page.s, url)
    if outside:
        fail("%s: requests leave the file: %s" % (name, ", ".join(outside[:5])))
    else:
        ok("%s: %d request(s), none leaves the file" % (name, len(requests)))
    if errors:
        fail("%s: console: %s" % (name, " | ".join(errors[:5])))
    else:
        ok("%s: no console error or warning" % name)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--report", required=True)
    ap.add_argument("--viewer", required=True)
    ap.add_argument("--chromium", default="chromium")
    ap.add_argument("--shots", default="out/browser")
    a = ap.parse_args()
    os.makedirs(a.shots, exist_ok=True)
    with tempfile.TemporaryDirectory() as profile:
        browser = Browser(a.chromium, profile)
        try:
            version = browser.send("Browser.getVersion")
            ok("browser %s" % version.get("product"))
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
