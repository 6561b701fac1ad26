"""The rehearsal view in a real browser: starts `skyshow run SHOW --view`,
opens the page in headless Chromium (Debian's `chromium`) over the DevTools
protocol and checks what a show designer would see. Prints a JSON summary.

    python3 view_browser.py --skyshow BIN --show SHOW.yaml --check
        the page loads with no console errors; the state it shows is the
        run's; a broken save of SHOW.yaml shows its diagnostic (file:line)
        on the page, and putting the file back clears it
    python3 view_browser.py --skyshow BIN --show SHOW.yaml --screenshot PNG
        the picture in docs/images/ (after --warmup-s seconds of the run, as
        a catch is about to happen)
    python3 view_browser.py --skyshow BIN --show SHOW.yaml --measure-s S
        S seconds with no page open, then S seconds with the page open: the
        loop's missed ticks in each (an overrun makes the loop miss a deadline), and how late the page showed each
        transition (docs/BENCHMARKS.md)

Extra arguments after `--` go to `skyshow run`.
"""
import argparse
import asyncio
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

import websockets


def chromium_binary():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    sys.exit("view_browser.py: no chromium (Debian's `chromium` package; .ci/test installs it)")


def start_skyshow(binary, show, extra):
    cmd = [binary, "run", show, "--view", "127.0.0.1:0", "--no-record", "--status-s", "0"] + extra
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        m = re.search(r"rehearsal view is at (http://[0-9.]+:\d+/)", line)
        if m:
            return proc, m.group(1), lines
    proc.kill()
    sys.exit("skyshow did not start its view:\n" + "".join(lines))


def api_state(url):
    with urllib.request.urlopen(url + "api/state", timeout=5) as r:
        return json.load(r)


class Browser:
    """One headless Chromium with one page, driven over DevTools."""

    def __init__(self):
        self.profile = tempfile.mkdtemp(prefix="skyshow-chromium-")
        self.proc = subprocess.Popen(
            [chromium_binary(), "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
             "--no-default-browser-check", "--disable-extensions", "--hide-scrollbars",
             "--remote-debugging-port=0", "--user-data-dir=" + self.profile,
             "--window-size=1400,1700", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 60
        self.port = None
        while time.monotonic() < deadline and self.port is None:
            line = self.proc.stderr.readline()
            if not line:
                break
            m = re.search(r"DevTools listening on ws://[^:]+:(\d+)/", line)
            if m:
                self.port = int(m.group(1))
        if self.port is None:
            self.close()
            sys.exit("chromium did not start its DevTools endpoint")
        self.next_id = 0
        self.errors = []
        self.ws = None

    async def open(self):
        deadline = time.monotonic() + 30
        while True:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/json/list", timeout=5) as r:
                    pages = [p for p in json.load(r) if p.get("type") == "page"]
                if pages:
                    break
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError("chromium has no page")
            await asyncio.sleep(0.2)
        self.ws = await websockets.connect(pages[0]["webSocketDebuggerUrl"], max_size=None)
        self.pending = {}
        self.reader = asyncio.create_task(self.read())
        for method in ("Runtime.enable", "Log.enable", "Page.enable"):
            await self.call(method)

    async def read(self):
        async for raw in self.ws:
            m = json.loads(raw)
            if "id" in m:
                fut = self.pending.pop(m["id"], None)
                if fut and not fut.done():
                    fut.set_result(m)
                continue
            method, params = m.get("method"), m.get("params", {})
            if method == "Runtime.exceptionThrown":
                d = params.get("exceptionDetails", {})
                self.errors.append("exception: " + str(d.get("exception", {}).get("description") or d.get("text")))
            elif method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
                self.errors.append("console.error: " + " ".join(str(a.get("value", a.get("description"))) for a in params.get("args", [])))
            elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
                e = params["entry"]
                self.errors.append("log: " + e.get("text", "") + " " + e.get("url", ""))

    async def call(self, method, **params):
        self.next_id += 1
        fut = asyncio.get_running_loop().create_future()
        self.pending[self.next_id] = fut
        await self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        m = await asyncio.wait_for(fut, timeout=30)
        if "error" in m:
            raise RuntimeError(f"{method}: {m['error']}")
        return m.get("result", {})

    async def js(self, expression):
        r = await self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expression}: {r['exceptionDetails']}")
        return r.get("result", {}).get("value")

    async def wait_for(self, expression, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            v = await self.js(expression)
            if v:
                return v
            await asyncio.sleep(0.1)
        return None

    def close(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        shutil.rmtree(self.profile, ignore_errors=True)


SHOWN = "JSON.stringify({text: document.getElementById('state').textContent, active: [...document.querySelectorAll('#graph .state.active')].map(g => g.dataset.state), tick: window.skyshow.tick && window.skyshow.tick.tick})"


async def check(browser, url, show):
    out = {"loaded": False, "state_matches": False, "broken_shown": None, "cleared": False}
    await browser.call("Page.navigate", url=url)
    out["loaded"] = bool(await browser.wait_for("window.skyshow && window.skyshow.connected && !!window.skyshow.tick && !!document.querySelector('#graph svg')", 30))
    # The state the page shows is the run's (the page and the snapshot are
    # read a moment apart: a transition in between is tried again).
    for _ in range(40):
        shown = json.loads(await browser.js(SHOWN))
        run = api_state(url)["tick"]["state"]
        again = json.loads(await browser.js(SHOWN))
        if shown["text"] == run == again["text"] and shown["active"] == [run]:
            out["state_matches"] = True
            out["state"] = run
            break
        await asyncio.sleep(0.25)
    # A broken save: an unknown target state on a line of the show.
    with open(show) as f:
        good = f.read()
    lines = good.splitlines(keepends=True)
    line_no = next(i for i, l in enumerate(lines) if re.search(r"\bto: wait\b", l))
    lines[line_no] = lines[line_no].replace("to: wait", "to: nowhere_at_all", 1)
    with open(show + ".tmp", "w") as f:
        f.write("".join(lines))
    os.replace(show + ".tmp", show)
    name = os.path.basename(show)
    shown = await browser.wait_for(
        "document.getElementById('disk').className === 'broken' && document.getElementById('diagnostics').textContent", 20)
    out["broken_shown"] = shown
    out["broken_line"] = line_no + 1
    out["broken_located"] = bool(shown) and f"{name}:{line_no + 1}:" in shown and "nowhere_at_all" in shown
    with open(show + ".tmp", "w") as f:
        f.write(good)
    os.replace(show + ".tmp", show)
    out["cleared"] = bool(await browser.wait_for(
        "document.getElementById('disk').className === 'ok' && document.getElementById('diagnostics').textContent === ''", 20))
    await asyncio.sleep(0.5)
    out["transitions_shown"] = await browser.js("window.skyshow.transitionsShown")
    return out


async def screenshot(browser, url, path, warmup_s):
    await browser.call("Emulation.setDeviceMetricsOverride", width=1400, height=1500, deviceScaleFactor=1, mobile=False)
    await browser.call("Page.navigate", url=url)
    await browser.wait_for("window.skyshow && window.skyshow.connected && !!window.skyshow.tick", 30)
    await asyncio.sleep(warmup_s)
    # A moment with a ball in flight and its catch predicted, if one comes.
    await browser.wait_for("!!(window.skyshow.tick && window.skyshow.tick.catch && window.skyshow.tick.catch.in_s < 0.25)", 30)
    shot = await browser.call("Page.captureScreenshot", format="png")
    import base64
    with open(path, "wb") as f:
        f.write(base64.b64decode(shot["data"]))
    return {"screenshot": path}


def quantile(xs, q):
    if not xs:
        return None
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


async def measure(url, seconds):
    t0 = api_state(url)["tick"]
    await asyncio.sleep(seconds)
    t1 = api_state(url)["tick"]
    browser = Browser()
    try:
        await browser.open()
        await browser.call("Page.navigate", url=url)
        await browser.wait_for("window.skyshow && window.skyshow.connected", 30)
        t2 = api_state(url)["tick"]
        await asyncio.sleep(seconds)
        t3 = api_state(url)["tick"]
        lat = await browser.js("window.skyshow.latencies")
        errors = browser.errors
    finally:
        browser.close()
    return {
        "closed": {"seconds": t1["t_s"] - t0["t_s"], "ticks": t1["tick"] - t0["tick"], "missed_ticks": t1["missed_ticks"] - t0["missed_ticks"]},
        "open": {"seconds": t3["t_s"] - t2["t_s"], "ticks": t3["tick"] - t2["tick"], "missed_ticks": t3["missed_ticks"] - t2["missed_ticks"]},
        "transitions": len(lat),
        "latency_ms": {"p50": quantile(lat, 0.5), "p90": quantile(lat, 0.9), "p99": quantile(lat, 0.99), "max": max(lat) if lat else None},
        "errors": errors,
    }


async def main(a, extra):
    proc, url, lines = start_skyshow(a.skyshow, a.show, extra)
    out = {"url": url}
    try:
        if a.measure_s:
            out.update(await measure(url, a.measure_s))
        else:
            browser = Browser()
            try:
                await browser.open()
                if a.check:
                    out.update(await check(browser, url, a.show))
                if a.screenshot:
                    out.update(await screenshot(browser, url, a.screenshot, a.warmup_s))
                out["errors"] = browser.errors
            finally:
                browser.close()
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            rest, _ = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            rest, _ = proc.communicate()
        out["skyshow_exit"] = proc.returncode
        out["skyshow_panicked"] = "panicked" in "".join(lines) + (rest or "")
    print(json.dumps(out))


if __name__ == "__main__":
    argv = sys.argv[1:]
    extra = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    p = argparse.ArgumentParser()
    p.add_argument("--skyshow", required=True)
    p.add_argument("--show", required=True)
    p.add_argument("--check", action="store_true")
    p.add_argument("--screenshot")
    p.add_argument("--warmup-s", type=float, default=12.0)
    p.add_argument("--measure-s", type=float)
    asyncio.run(main(p.parse_args(argv), extra))
