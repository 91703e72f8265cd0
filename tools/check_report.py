#!/usr/bin/python3
"""Check that a self-contained HTML report renders cleanly in headless Chromium.

Usage (run with Debian's interpreter, not whatever ``python3`` is first on PATH):

    /usr/bin/python3 tools/check_report.py REPORT.html --screenshot OUT.png \
        [--expect-selector 'svg.heatmap rect' --min-count 25] [--timeout 60]

The report is opened from its file:// URL in a throw-away headless Chromium
profile, driven through the Chrome DevTools Protocol (CDP) over a websocket.
After ``Page.loadEventFired`` (plus a short settling delay) the following is
verified; every problem found is listed, not just the first one:

1. Console: no ``console.error``/``console.assert`` calls
   (``Runtime.consoleAPICalled``), no uncaught exceptions
   (``Runtime.exceptionThrown``) and no error-level browser log entries
   (``Log.entryAdded``: failed resource loads, CSP violations, ...).
   Console warnings are printed as notes but do not fail the check.
2. Network: the only requests allowed (``Network.requestWillBeSent``,
   ``Network.webSocketCreated``) are the report's own file:// URL and
   in-page URLs (``data:``, ``blob:``, ``about:``).  Anything else -- http(s),
   ws(s), other file:// paths -- is reported by URL.
3. Screenshot: a full-page PNG (``Page.captureScreenshot`` clipped to the
   document's content size) is written to ``--screenshot``.  It is decoded
   with PIL and must not be blank: it needs at least ``--min-colours``
   distinct colours and at least ``--min-ink`` (a fraction) of its pixels
   must differ from the background colour (the most frequent colour).
4. Selectors: each ``--expect-selector CSS`` must match at least N elements
   (``document.querySelectorAll(CSS).length``).  ``--min-count N`` sets N for
   the ``--expect-selector`` just before it; given before any selector it sets
   the default for selectors without their own count (otherwise 1).

Noise rule for ``Log.entryAdded``: CDP is attached to the report's own page
target only, so browser-internal chatter (component updater, sync, GPU, ...)
never reaches it; it goes to Chromium's stderr, which is ignored.  Of the page
target's log entries, only those with level ``error`` that arrive *after*
navigation to the report has started are considered, and an entry counts when
  - its source is ``network``, ``security`` or ``javascript`` (failed loads,
    CSP violations, script errors -- always about this page), or
  - its url is empty, the report itself, or a URL this page requested.
Any other error entry (e.g. with a chrome:// or extension URL) is treated as
Chromium noise and ignored.  Console API messages are taken from the Runtime
domain only, so they are never counted twice.

Network isolation: besides the usual quiet-profile flags, Chromium is started
with a dead proxy (``--proxy-server=127.0.0.1:9``) and a host-resolver rule
that resolves nothing.  A report that tries to fetch e.g.
``http://example.com/a.png`` is still *detected* (the request is announced
before it fails), but nothing ever leaves the machine and the attempt fails
at once instead of hanging until a network timeout.

Chromium runs in its own process group with a fresh ``--user-data-dir``; the
group is killed and the directory removed in all cases (``try/finally``), and
an overall ``--timeout`` (SIGALRM) bounds the whole run so CI cannot hang.

Exit status: 0 all checks passed (a one-line summary is printed),
1 one or more checks failed (problems listed on stderr),
2 the check could not be carried out (bad arguments, Chromium did not start,
overall timeout, ...).

Dependencies (Debian packages only): ``chromium``, ``python3-websocket``
(websocket-client), ``python3-pil``.
"""

import argparse
import base64
import http.client
import json
import math
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.parse

try:
    import websocket  # Debian: python3-websocket
except ImportError:  # pragma: no cover - environment problem
    websocket = None

try:
    from PIL import Image  # Debian: python3-pil
except ImportError:  # pragma: no cover - environment problem
    Image = None

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = [
    "--headless=new",
    "--no-sandbox",  # required when running as root in a container
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-default-apps",
    "--hide-scrollbars",
    "--mute-audio",
    # Network isolation: detect request attempts, never perform them.
    "--proxy-server=http://127.0.0.1:9",
    "--proxy-bypass-list=<-loopback>",
    "--host-resolver-rules=MAP * ~NOTFOUND",
    "--remote-debugging-port=0",
]
ALLOWED_SCHEMES = {"data", "blob", "about"}
PAGE_LOG_SOURCES = {"network", "security", "javascript"}
MAX_SCREENSHOT_HEIGHT = 16384  # CSS px; longer pages are clipped


class SetupError(Exception):
    """The check could not be performed (exit status 2)."""


class OverallTimeout(SetupError):
    """Raised from SIGALRM when --timeout expires."""


class Progress:
    """What the checker is doing right now, for the overall-timeout message."""

    stage = "starting"


def _stage(text):
    Progress.stage = text


# --------------------------------------------------------------------------
# Chromium process management
# --------------------------------------------------------------------------

class Browser:
    """A headless Chromium with a private profile, usable as a context manager."""

    def __init__(self, executable, window_size):
        self.executable = executable
        self.window_size = window_size
        self.root = None
        self.proc = None
        self.log = None
        self.port = None

    def __enter__(self):
        self.root = tempfile.mkdtemp(prefix="check_report-")
        profile = os.path.join(self.root, "profile")
        os.mkdir(profile)
        self.log = open(os.path.join(self.root, "chromium.log"), "wb")
        cmd = [self.executable, *CHROMIUM_FLAGS,
               "--window-size=%d,%d" % self.window_size,
               "--user-data-dir=" + profile, "about:blank"]
        try:
            self.proc = subprocess.Popen(
                cmd, stdin=subprocess.DEVNULL, stdout=self.log,
                stderr=subprocess.STDOUT, start_new_session=True,
                # Chromium's own scratch files go under root, removed with it.
                env=dict(os.environ, TMPDIR=self.root))
        except OSError as exc:
            self.close()
            raise SetupError("cannot start %s: %s" % (self.executable, exc))
        return self

    def __exit__(self, *exc_info):
        self.close()
        return False

    def log_tail(self, lines=15):
        try:
            with open(os.path.join(self.root, "chromium.log"), "rb") as fh:
                text = fh.read().decode("utf-8", "replace")
        except OSError:
            return ""
        return "\n".join(text.splitlines()[-lines:])

    def wait_for_port(self, timeout):
        """Read the DevTools port Chromium writes into its profile dir."""
        path = os.path.join(self.root, "profile", "DevToolsActivePort")
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise SetupError("chromium exited early (status %s):\n%s"
                                 % (self.proc.returncode, self.log_tail()))
            try:
                with open(path) as fh:
                    lines = fh.read().split()
                if len(lines) >= 2 and lines[0].isdigit():
                    self.port = int(lines[0])
                    return self.port
            except OSError:
                pass
            time.sleep(0.05)
        raise SetupError("chromium did not report a DevTools port within %gs:\n%s"
                         % (timeout, self.log_tail()))

    def page_websocket_url(self, timeout):
        """Return the debugger websocket URL of the initial page target."""
        deadline = time.monotonic() + timeout
        last_error = None
        while time.monotonic() < deadline:
            try:
                # http.client straight to loopback: no proxy env vars involved.
                conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=5)
                conn.request("GET", "/json/list")
                targets = json.loads(conn.getresponse().read().decode("utf-8"))
                conn.close()
                for target in targets:
                    if target.get("type") == "page" and target.get("webSocketDebuggerUrl"):
                        return target["webSocketDebuggerUrl"]
                last_error = "no page target yet"
            except (OSError, ValueError, http.client.HTTPException) as exc:
                last_error = exc
            time.sleep(0.1)
        raise SetupError("no DevTools page target found: %s" % last_error)

    def close(self):
        # Cleanup is bounded by its own waits; don't let the overall-timeout
        # alarm interrupt it half-way and leak a browser or a temp dir.
        signal.setitimer(signal.ITIMER_REAL, 0)
        if self.proc is not None and self.proc.poll() is None:
            for sig, grace in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
                try:
                    os.killpg(self.proc.pid, sig)  # our own process group only
                except ProcessLookupError:
                    break
                try:
                    self.proc.wait(timeout=grace)
                    break
                except subprocess.TimeoutExpired:
                    continue
        if self.proc is not None:
            # Reap stragglers of the group (renderer/zygote) if any survive.
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            self.proc = None
        if self.log is not None:
            self.log.close()
            self.log = None
        if self.root is not None:
            for _ in range(10):
                shutil.rmtree(self.root, ignore_errors=True)
                if not os.path.exists(self.root):
                    break
                time.sleep(0.2)
            self.root = None


# --------------------------------------------------------------------------
# Minimal CDP client
# --------------------------------------------------------------------------

class CDPClient:
    """Synchronous CDP session over one websocket; records every event."""

    def __init__(self, ws_url, timeout):
        try:
            self.ws = websocket.create_connection(
                ws_url, timeout=timeout, suppress_origin=True,
                http_no_proxy=["127.0.0.1", "localhost"])
        except (OSError, websocket.WebSocketException) as exc:
            raise SetupError("cannot connect to %s: %s" % (ws_url, exc))
        self.next_id = 0
        self.events = []  # (method, params) in arrival order

    def close(self):
        try:
            self.ws.close()
        except Exception:  # noqa: BLE001 - best effort on shutdown
            pass

    def _receive(self, deadline):
        """Receive one message (dict) or return None when deadline passed."""
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return None
        self.ws.settimeout(remaining)
        try:
            raw = self.ws.recv()
        except websocket.WebSocketTimeoutException:
            return None
        except (OSError, websocket.WebSocketException) as exc:
            raise SetupError("DevTools connection lost: %s" % exc)
        message = json.loads(raw)
        if "method" in message and "id" not in message:
            self.events.append((message["method"], message.get("params", {})))
        return message

    def call(self, method, params=None, timeout=30.0):
        """Send a command and return its result (raises SetupError on error)."""
        self.next_id += 1
        msg_id = self.next_id
        self.ws.send(json.dumps({"id": msg_id, "method": method,
                                 "params": params or {}}))
        deadline = time.monotonic() + timeout
        while True:
            message = self._receive(deadline)
            if message is None:
                raise SetupError("no reply to %s within %gs" % (method, timeout))
            if message.get("id") == msg_id:
                if "error" in message:
                    raise SetupError("%s failed: %s" % (method, message["error"]))
                return message.get("result", {})

    def wait_for_event(self, method, start_index, timeout):
        """Wait until `method` appears in events[start_index:]; True if seen."""
        deadline = time.monotonic() + timeout
        while True:
            if any(m == method for m, _ in self.events[start_index:]):
                return True
            if self._receive(deadline) is None:
                return False

    def drain(self, seconds):
        """Keep collecting events for `seconds`."""
        deadline = time.monotonic() + seconds
        while self._receive(deadline) is not None:
            pass


# --------------------------------------------------------------------------
# Event analysis
# --------------------------------------------------------------------------

def _strip_fragment(url):
    return urllib.parse.urldefrag(url)[0]


def _remote_object_text(obj):
    if "value" in obj:
        value = obj["value"]
        return value if isinstance(value, str) else json.dumps(value)
    return obj.get("description") or obj.get("unserializableValue") or obj.get("type", "?")


def _where(stack_or_details):
    """Short 'url:line' location of a stack trace / exception details."""
    frames = (stack_or_details or {}).get("callFrames") or []
    if frames:
        f = frames[0]
        return " (at %s:%d)" % (f.get("url") or "<inline>", f.get("lineNumber", 0) + 1)
    return ""


def analyse_events(events, page_url):
    """Return (problems, notes) from the CDP events recorded since navigation."""
    page = _strip_fragment(page_url)
    problems, notes = [], []
    requested = set()

    def request_problem(url, kind):
        scheme = urllib.parse.urlsplit(url).scheme.lower()
        if scheme in ALLOWED_SCHEMES or _strip_fragment(url) == page:
            return
        msg = "network: %s to %s" % (kind, url)
        if msg not in problems:
            problems.append(msg)

    for method, params in events:
        if method == "Network.requestWillBeSent":
            url = params.get("request", {}).get("url", "")
            requested.add(url)
            request_problem(url, "request")
        elif method == "Network.webSocketCreated":
            url = params.get("url", "")
            requested.add(url)
            request_problem(url, "websocket")

    for method, params in events:
        if method == "Runtime.consoleAPICalled":
            kind = params.get("type")
            text = " ".join(_remote_object_text(a) for a in params.get("args", []))
            where = _where(params.get("stackTrace"))
            if kind in ("error", "assert"):
                problems.append("console.%s: %s%s" % (kind, text, where))
            elif kind == "warning":
                notes.append("console.warn: %s%s" % (text, where))
        elif method == "Runtime.exceptionThrown":
            det = params.get("exceptionDetails", {})
            exc = det.get("exception") or {}
            text = exc.get("description") or det.get("text") or "exception"
            where = ""
            if det.get("url") or det.get("lineNumber") is not None:
                where = " (at %s:%d)" % (det.get("url") or "<inline>",
                                         det.get("lineNumber", 0) + 1)
            problems.append("uncaught exception: %s%s" % (text.splitlines()[0], where))
        elif method == "Log.entryAdded":
            entry = params.get("entry", {})
            level, source = entry.get("level"), entry.get("source")
            url = entry.get("url") or ""
            about_page = (source in PAGE_LOG_SOURCES or not url
                          or _strip_fragment(url) == page or url in requested)
            if not about_page:
                continue
            text = entry.get("text", "")
            suffix = " [%s]" % url if url and url not in text else ""
            if level == "error":
                problems.append("log %s error: %s%s" % (source, text, suffix))
            elif level == "warning":
                notes.append("log %s warning: %s%s" % (source, text, suffix))
    return problems, notes


# --------------------------------------------------------------------------
# Screenshot
# --------------------------------------------------------------------------

def capture_full_page(cdp, path):
    """Write a full-page PNG screenshot to `path`."""
    metrics = cdp.call("Page.getLayoutMetrics")
    size = metrics.get("cssContentSize") or metrics.get("contentSize") or {}
    view = metrics.get("cssLayoutViewport") or metrics.get("layoutViewport") or {}
    width = max(1, math.ceil(max(size.get("width", 0), view.get("clientWidth", 0))))
    height = max(1, math.ceil(max(size.get("height", 0), view.get("clientHeight", 0))))
    height = min(height, MAX_SCREENSHOT_HEIGHT)
    shot = cdp.call("Page.captureScreenshot", {
        "format": "png", "captureBeyondViewport": True, "fromSurface": True,
        "clip": {"x": 0, "y": 0, "width": width, "height": height, "scale": 1},
    }, timeout=60)
    data = base64.b64decode(shot["data"])
    out = pathlib.Path(path)
    if out.parent and not out.parent.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(data)


def analyse_png(path, min_colours, min_ink):
    """Return (problems, distinct_colours, ink_fraction, (w, h)) for a PNG."""
    with Image.open(path) as img:
        img.load()
        rgb = img.convert("RGB")
    w, h = rgb.size
    total = w * h
    colours = rgb.getcolors(maxcolors=total) or []
    distinct = len(colours)
    background = max(colours)[0] if colours else total
    ink = 1.0 - background / total if total else 0.0
    problems = []
    if distinct < min_colours or ink < min_ink:
        problems.append(
            "screenshot looks blank: %d distinct colour(s) (need >= %d), "
            "%.2f%% non-background pixels (need >= %.2f%%)"
            % (distinct, min_colours, 100 * ink, 100 * min_ink))
    return problems, distinct, ink, (w, h)


# --------------------------------------------------------------------------
# Selectors
# --------------------------------------------------------------------------

def count_selector(cdp, selector):
    """Return (count, error) for document.querySelectorAll(selector)."""
    expr = "document.querySelectorAll(%s).length" % json.dumps(selector)
    res = cdp.call("Runtime.evaluate", {"expression": expr, "returnByValue": True})
    if "exceptionDetails" in res:
        det = res["exceptionDetails"]
        msg = (det.get("exception") or {}).get("description") or det.get("text")
        return None, msg.splitlines()[0] if msg else "evaluation failed"
    return int(res.get("result", {}).get("value", 0)), None


# --------------------------------------------------------------------------
# Main flow
# --------------------------------------------------------------------------

class _SelectorAction(argparse.Action):
    """--expect-selector CSS: append [CSS, None] (count filled in later)."""

    def __call__(self, parser, namespace, value, option_string=None):
        selectors = list(getattr(namespace, self.dest) or [])
        selectors.append([value, None])
        setattr(namespace, self.dest, selectors)


class _MinCountAction(argparse.Action):
    """--min-count N: applies to the preceding selector, else is the default."""

    def __call__(self, parser, namespace, value, option_string=None):
        selectors = getattr(namespace, self.dest) or []
        if selectors:
            selectors[-1][1] = value
        else:
            namespace.default_min_count = value


def parse_args(argv):
    p = argparse.ArgumentParser(
        description="Verify that a self-contained HTML report renders in headless "
                    "Chromium without console errors or network requests, and "
                    "save a non-blank full-page screenshot.")
    p.add_argument("report", help="HTML report to check")
    p.add_argument("--screenshot", required=True, metavar="OUT.png",
                   help="where to write the full-page PNG screenshot")
    p.add_argument("--expect-selector", action=_SelectorAction, dest="selectors",
                   default=[], metavar="CSS",
                   help="CSS selector that must match (repeatable)")
    p.add_argument("--min-count", action=_MinCountAction, dest="selectors",
                   type=int, metavar="N",
                   help="minimum matches for the preceding --expect-selector "
                        "(before any selector: the default; default 1)")
    p.add_argument("--timeout", type=float, default=60.0,
                   help="overall time limit in seconds (default 60)")
    p.add_argument("--load-timeout", type=float, default=30.0,
                   help="seconds to wait for the load event (default 30)")
    p.add_argument("--settle", type=float, default=0.5,
                   help="seconds to keep listening after load (default 0.5)")
    p.add_argument("--min-colours", type=int, default=8,
                   help="distinct colours required in the screenshot (default 8)")
    p.add_argument("--min-ink", type=float, default=0.01,
                   help="fraction of non-background pixels required (default 0.01)")
    p.add_argument("--window-size", default="1280,800", metavar="W,H",
                   help="browser viewport (default 1280,800)")
    p.add_argument("--chromium", default=CHROMIUM, help="Chromium executable")
    args = p.parse_args(argv)

    default = getattr(args, "default_min_count", 1)
    args.selectors = [(sel, default if n is None else n) for sel, n in args.selectors]
    if any(n < 0 for _, n in args.selectors):
        p.error("--min-count must not be negative")
    try:
        w, h = (int(v) for v in args.window_size.split(","))
        args.window_size = (w, h)
    except ValueError:
        p.error("--window-size must look like 1280,800")
    if args.timeout <= 0 or args.load_timeout <= 0:
        p.error("timeouts must be positive")
    return args


def run_checks(args, page_url):
    """Drive Chromium; return (problems, notes, summary dict)."""
    problems = []
    with Browser(args.chromium, args.window_size) as browser:
        _stage("waiting for Chromium to start")
        browser.wait_for_port(timeout=20)
        cdp = CDPClient(browser.page_websocket_url(timeout=10), timeout=30)
        try:
            _stage("enabling DevTools domains")
            for domain in ("Page", "Runtime", "Log", "Network"):
                cdp.call(domain + ".enable")
            nav_start = len(cdp.events)
            _stage("loading the report")
            nav = cdp.call("Page.navigate", {"url": page_url}, timeout=args.load_timeout)
            if nav.get("errorText"):
                problems.append("navigation failed: %s" % nav["errorText"])
            if not cdp.wait_for_event("Page.loadEventFired", nav_start, args.load_timeout):
                problems.append("load event not fired within %gs" % args.load_timeout)
            cdp.drain(args.settle)

            _stage("counting selector matches")
            counts = {}
            for selector, minimum in args.selectors:
                n, err = count_selector(cdp, selector)
                if err:
                    problems.append("selector %r: invalid (%s)" % (selector, err))
                    continue
                counts[selector] = n
                if n < minimum:
                    problems.append("selector %r matched %d element(s), expected >= %d"
                                    % (selector, n, minimum))

            _stage("taking the screenshot")
            capture_full_page(cdp, args.screenshot)
            cdp.drain(0.1)  # pick up anything logged meanwhile
            event_problems, notes = analyse_events(cdp.events[nav_start:], page_url)
        finally:
            cdp.close()
    png_problems, distinct, ink, size = analyse_png(
        args.screenshot, args.min_colours, args.min_ink)
    summary = {"counts": counts, "distinct": distinct, "ink": ink, "size": size}
    return event_problems + problems + png_problems, notes, summary


def _on_alarm(signum, frame):
    raise OverallTimeout("overall timeout expired")


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    prog = "check_report"
    if websocket is None or Image is None:
        missing = [n for n, m in (("python3-websocket", websocket), ("python3-pil", Image))
                   if m is None]
        print("%s: missing Debian package(s): %s (run with /usr/bin/python3)"
              % (prog, ", ".join(missing)), file=sys.stderr)
        return 2
    report = pathlib.Path(args.report)
    if not report.is_file():
        print("%s: no such report: %s" % (prog, report), file=sys.stderr)
        return 2
    page_url = report.resolve().as_uri()

    signal.signal(signal.SIGALRM, _on_alarm)
    signal.setitimer(signal.ITIMER_REAL, args.timeout)
    try:
        problems, notes, summary = run_checks(args, page_url)
    except OverallTimeout:
        print("%s: ERROR %s: gave up after the overall timeout of %gs while %s "
              "(page hung or Chromium unresponsive?)"
              % (prog, report, args.timeout, Progress.stage), file=sys.stderr)
        return 2
    except SetupError as exc:
        print("%s: ERROR %s: %s" % (prog, report, exc), file=sys.stderr)
        return 2
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)

    for note in notes:
        print("%s: note: %s" % (prog, note), file=sys.stderr)
    if problems:
        print("%s: FAIL %s: %d problem(s):" % (prog, report, len(problems)),
              file=sys.stderr)
        for problem in problems:
            print("  - " + problem, file=sys.stderr)
        print("  (screenshot: %s)" % args.screenshot, file=sys.stderr)
        return 1

    found = ", ".join("%r: %d" % kv for kv in summary["counts"].items()) or "no selectors"
    print("%s: OK %s: elements %s; %d distinct colours, %.1f%% ink; "
          "screenshot %s (%dx%d)"
          % (prog, report, found, summary["distinct"], 100 * summary["ink"],
             args.screenshot, *summary["size"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
