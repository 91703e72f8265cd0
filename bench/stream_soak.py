#!/usr/bin/python3
"""Soak run of the live-stream service: `underfoot stream` fed 10^8 simulated foot-force samples.

Run with Debian's interpreter after a release build (underfoot and underfoot_stream_feed):
    /usr/bin/python3 bench/stream_soak.py [--build-dir build/release] [--samples 1e8]
        [--framing binary|text] [--out bench/results/stream_soak.json] [--smoke]

Steps: simulate a walk and train a model with the CLI; then
    underfoot_stream_feed --samples N --framing F --sums S |
        underfoot stream -m m.model -i - --framing F --health H -q
with the stream's stdout counted (never kept), its VmRSS sampled from /proc/PID/status every
--rss-interval s, and one SIGUSR1 half-way (its health line must appear on stderr). At the end:

- the exact mean and population variance of each channel, from the feeder's integer sums
  (Python integers and fractions), against the running statistics of the health file: relative
  difference <= 1e-9;
- input.samples == N; malformed, out_of_range, gaps, missed_samples, repeated, late all 0; the
  health's byte count equal to the bytes fed (and, binary, its frame count to the frames fed); as
  many JSON lines on stdout as recognizer.strides;
- memory flat: max VmRSS after the first 10 % of the stream's wall time minus the VmRSS at 10 %
  < 1 MiB.

Throughput is samples / wall time of the stream process (from the moment the feeder's first bytes
are waiting in the pipe, so the feeder's simulation is not counted). The result goes to --out as
JSON; exit status 1 when a check failed, 2 on bad input or a missing tool.
"""
import argparse
import datetime
import fractions
import json
import os
import pathlib
import re
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import bench_common  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
REL_TOL = 1e-9
RSS_GROWTH_LIMIT_KIB = 1024
FULL_SAMPLES = "1e8"
SMOKE_SAMPLES = "2e6"
ZERO_COUNTERS = ("malformed", "out_of_range", "gaps", "missed_samples", "repeated", "late")
LABEL_RE = re.compile(rb'"label":"([^"]*)"')


class SoakError(Exception):
    """Bad input, a missing tool or a failing step: exit status 2."""


def Log(msg):
    print(msg, file=sys.stderr, flush=True)


def ParseCount(text):
    """'1e8', '2.5e6' or '100000000' -> int; the value must be an exact non-negative integer."""
    try:
        v = fractions.Fraction(text.strip())
    except (ValueError, ZeroDivisionError):
        raise SoakError(f"--samples {text!r}: not a number")
    if v.denominator != 1 or v < 0:
        raise SoakError(f"--samples {text!r}: not a non-negative integer")
    return int(v)


def Run(cmd, **kw):
    """Runs a command to completion; SoakError with its stderr if it fails."""
    Log("  $ " + " ".join(str(c) for c in cmd))
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    if p.returncode != 0:
        raise SoakError(f"{cmd[0]} failed ({p.returncode}): {(p.stderr or p.stdout).strip()[-2000:]}")
    return p


def FindTools(build_dir):
    """(underfoot, underfoot_stream_feed) in the build directory; SoakError if missing or if the CLI's
    stream has no --framing / --health yet."""
    build = pathlib.Path(build_dir)
    cli = build / "underfoot"
    feed = build / "bench" / "underfoot_stream_feed"
    for path, target in ((cli, "underfoot"), (feed, "underfoot_stream_feed")):
        if not (path.is_file() and os.access(path, os.X_OK)):
            raise SoakError(f"{path} not found (cmake --build {build_dir} --target {target} -j2)")
    help_text = subprocess.run([str(cli), "stream", "--help"], capture_output=True, text=True).stdout
    missing = [o for o in ("--framing", "--health") if o not in help_text]
    if missing:
        raise SoakError(f"{cli} stream has no {' / '.join(missing)} option yet (rebuild the service)")
    return cli, feed


def ReadStatusKib(pid, key):
    """A 'kB' field of /proc/PID/status (VmRSS, VmHWM), or None once the process is gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return None


class RssSampler(threading.Thread):
    """Samples VmRSS of a process every `interval` s into (seconds since t0, KiB) pairs."""

    def __init__(self, pid, t0, interval):
        super().__init__(daemon=True)
        self.pid, self.t0, self.interval = pid, t0, interval
        self.samples = []
        self.hwm_kib = None
        self.done = threading.Event()

    def run(self):
        """Samples until the process is gone or done is set."""
        next_t = time.monotonic()
        while not self.done.is_set():
            rss = ReadStatusKib(self.pid, "VmRSS")
            if rss is None:
                break
            self.samples.append((time.monotonic() - self.t0, rss))
            self.hwm_kib = ReadStatusKib(self.pid, "VmHWM") or self.hwm_kib
            next_t += self.interval
            self.done.wait(max(0.0, next_t - time.monotonic()))


class OutputCounter(threading.Thread):
    """Reads the stream's stdout in chunks: counts lines and labels, keeps the first and last line."""

    def __init__(self, pipe):
        super().__init__(daemon=True)
        self.pipe = pipe
        self.lines = 0
        self.bytes = 0
        self.labels = {}
        self.first = None
        self.last = None

    def run(self):
        """Reads until end of file."""
        tail = b""
        while True:
            chunk = self.pipe.read1(1 << 20) if hasattr(self.pipe, "read1") else self.pipe.read(1 << 20)
            if not chunk:
                break
            self.bytes += len(chunk)
            data = tail + chunk
            cut = data.rfind(b"\n") + 1
            whole, tail = data[:cut], data[cut:]
            if not whole:
                continue
            self.lines += whole.count(b"\n")
            for m in LABEL_RE.finditer(whole):
                k = m.group(1).decode()
                self.labels[k] = self.labels.get(k, 0) + 1
            if self.first is None:
                self.first = whole[: whole.find(b"\n")].decode()
            self.last = whole[whole.rfind(b"\n", 0, len(whole) - 1) + 1: -1].decode()
        if tail:  # a last line without '\n'
            self.lines += 1
            self.last = tail.decode(errors="replace")


def ExactStats(channel):
    """Exact mean and population variance (Fractions) from a feeder channel's integer sums."""
    n, s, q = int(channel["count"]), int(channel["sum"]), int(channel["sum_squares"])
    if n == 0:
        raise SoakError(f"channel {channel['name']}: no samples")
    mean = fractions.Fraction(s, n)
    return mean, fractions.Fraction(q, n) - mean * mean


def RelDiff(value, exact):
    """|value - exact| / |exact| computed exactly (value is the health file's double)."""
    if value is None:
        return float("inf")
    d = abs(fractions.Fraction(value) - exact)
    return float(d / abs(exact)) if exact != 0 else float(d)


def RssSummary(samples, wall_s):
    """Summary of the VmRSS series and the flatness check: max after 10 % of the run minus the value at 10 %."""
    if not samples:
        return {"samples": 0}, "no VmRSS sample (the stream ended too quickly)"
    values = [kib for _, kib in samples]
    t10 = 0.1 * wall_s
    after = [(t, kib) for t, kib in samples if t >= t10]
    out = {"samples": len(samples), "interval_s": None, "first_kib": values[0], "min_kib": min(values),
           "max_kib": max(values), "last_kib": values[-1]}
    if len(samples) > 1:
        out["interval_s"] = round((samples[-1][0] - samples[0][0]) / (len(samples) - 1), 4)
    # A thinned series (at most ~50 points) for the record.
    step = max(1, len(samples) // 50)
    out["series"] = [[round(t, 3), kib] for t, kib in samples[::step]]
    if len(after) < 2:
        return out, f"only {len(after)} VmRSS sample(s) after 10 % of the run: cannot judge growth"
    at10 = after[0]
    growth = max(kib for _, kib in after) - at10[1]
    out.update({"t10_s": round(at10[0], 3), "at_10pct_kib": at10[1], "max_after_10pct_kib": max(kib for _, kib in after),
                "growth_after_10pct_kib": growth, "limit_kib": RSS_GROWTH_LIMIT_KIB})
    if growth >= RSS_GROWTH_LIMIT_KIB:
        return out, f"VmRSS grew by {growth} KiB after 10 % of the run (limit < {RSS_GROWTH_LIMIT_KIB} KiB)"
    return out, None


def FeederAlone(feed, framing, rows_per_frame, samples):
    """The feeder alone into /dev/null: its own throughput, to show it is not the bottleneck."""
    with tempfile.NamedTemporaryFile(suffix=".json") as sums:
        Run([feed, "--samples", samples, "--framing", framing, "--rows-per-frame", rows_per_frame, "-o", "/dev/null",
             "--sums", sums.name, "-q"])
        s = json.load(open(sums.name))
    return {"samples": s["samples"], "wall_s": s["wall_s"], "samples_per_s": s["samples_per_s"]}


def Soak(args, cli, feed, work):
    """The run itself; returns the result dict (its 'problems' list names every failed check)."""
    problems = []
    n = ParseCount(args.samples)
    if n == 0:
        raise SoakError("--samples must be > 0")

    Log("1. simulate a walk and train a model")
    Run([cli, "simulate", "-q", "foot_force", "-o", work / "walk.csv"])
    Run([cli, "train", "-q", "-i", work / "walk.csv", "-o", work / "m.model"])

    Log(f"2. feeder alone ({args.framing}) into /dev/null")
    alone = FeederAlone(feed, args.framing, args.rows_per_frame, str(min(n, 20_000_000)))
    Log(f"   {alone['samples_per_s']:.3g} samples/s")

    Log(f"3. soak: {n} samples, framing {args.framing}")
    sums_path, health_path = work / "feed_sums.json", work / "health.json"
    stream_err_path = work / "stream.err"
    feed_cmd = [str(feed), "--samples", str(n), "--framing", args.framing, "--rows-per-frame", str(args.rows_per_frame),
                "--sums", str(sums_path), "-q"]
    stream_cmd = [str(cli), "stream", "-m", str(work / "m.model"), "-i", "-", "--framing", args.framing,
                  "--health", str(health_path), "-q"]
    Log("  $ " + " ".join(feed_cmd) + " |\n      " + " ".join(stream_cmd))
    load_start = os.getloadavg()
    feeder = subprocess.Popen(feed_cmd, stdout=subprocess.PIPE)
    # Wait until the feeder (which simulates its walk first) has bytes in the pipe.
    while not select.select([feeder.stdout], [], [], 0.1)[0]:
        if feeder.poll() is not None:
            raise SoakError(f"the feeder exited ({feeder.returncode}) before writing anything")
    with open(stream_err_path, "wb") as err:
        t0 = time.monotonic()
        stream = subprocess.Popen(stream_cmd, stdin=feeder.stdout, stdout=subprocess.PIPE, stderr=err)
    feeder.stdout.close()  # the stream holds the read end now
    counter = OutputCounter(stream.stdout)
    counter.start()
    sampler = RssSampler(stream.pid, t0, args.rss_interval)
    sampler.start()

    # SIGUSR1 every --usr1-interval s while it runs: each must print a health line on stderr, and
    # none may disturb the input (a read interrupted by the signal must be resumed).
    usr1_sent = []
    next_usr1 = t0 + args.usr1_interval
    timeout_s = args.timeout if args.timeout else 60.0 + n / 2e5
    killed = False
    while True:
        pid, status, rusage = os.wait4(stream.pid, os.WNOHANG)
        if pid != 0:
            break
        now = time.monotonic()
        if not killed and now - t0 > timeout_s:
            problems.append(f"the stream did not finish within {timeout_s:.1f} s: stopped with SIGTERM")
            stream.terminate()
            killed = True
        elif killed and now - t0 > timeout_s + 10:
            stream.kill()
        if now >= next_usr1:
            try:
                os.kill(stream.pid, signal.SIGUSR1)
                usr1_sent.append(round(now - t0, 3))
            except ProcessLookupError:
                pass
            next_usr1 += args.usr1_interval
        time.sleep(0.005)
    wall = time.monotonic() - t0
    stream.returncode = os.waitstatus_to_exitcode(status)
    sampler.done.set()
    sampler.join()
    counter.join()
    feeder_rc = feeder.wait()
    load_end = os.getloadavg()

    if stream.returncode != 0:
        problems.append(f"stream exited with status {stream.returncode}: "
                        f"{stream_err_path.read_text(errors='replace').strip()[-1000:]}")
    if feeder_rc != 0:
        problems.append(f"feeder exited with status {feeder_rc}")
    try:
        sums = json.loads(sums_path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise SoakError(f"feeder sums {sums_path}: {e}")
    try:
        health = json.loads(health_path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        problems.append(f"health file {health_path}: {e}")
        health = {}
    if not sums.get("complete") or sums.get("samples") != n:
        problems.append(f"feeder wrote {sums.get('samples')} of {n} samples (stopped: {sums.get('stopped')})")
    fed = sums.get("samples", 0)

    # The SIGUSR1 health lines on stderr.
    seen = []
    other_stderr = []
    for line in stream_err_path.read_text(errors="replace").splitlines():
        try:
            j = json.loads(line)
        except json.JSONDecodeError:
            j = None
        if isinstance(j, dict) and j.get("type") == "health":
            seen.append(j.get("input", {}).get("samples"))
        elif line.strip():
            other_stderr.append(line)
    usr1 = {"sent": len(usr1_sent), "sent_at_s": usr1_sent[:20], "health_lines": len(seen),
            "samples_at_lines": seen[:20], "other_stderr_lines": other_stderr[:20]}
    if usr1_sent and not seen:
        problems.append(f"{len(usr1_sent)} SIGUSR1 sent, but no health line on the stream's stderr")
    if len(seen) > len(usr1_sent):
        problems.append(f"{len(seen)} health lines on stderr for {len(usr1_sent)} SIGUSR1")
    if any(not isinstance(x, int) for x in seen) or seen != sorted(seen):
        problems.append(f"input.samples of the SIGUSR1 health lines not increasing integers: {seen[:20]}")

    # Counters.
    inp = health.get("input", {})
    rec = health.get("recognizer", {})
    if health:
        if health.get("type") != "health":
            problems.append(f"health file type is {health.get('type')!r}")
        if inp.get("samples") != fed:
            problems.append(f"input.samples = {inp.get('samples')}, fed {fed}")
        for k in ZERO_COUNTERS:
            if inp.get(k, 0) != 0:
                problems.append(f"input.{k} = {inp.get(k)} on a clean stream (expected 0)")
        if "bytes" in inp and inp["bytes"] != sums.get("bytes"):
            problems.append(f"input.bytes = {inp['bytes']}, fed {sums.get('bytes')} bytes")
        if args.framing == "binary" and "frames" in inp and inp["frames"] != sums.get("frames"):
            problems.append(f"input.frames = {inp['frames']}, fed {sums.get('frames')} frames")
        if rec.get("strides") != counter.lines:
            problems.append(f"recognizer.strides = {rec.get('strides')}, but {counter.lines} JSON lines on stdout")

    # Running statistics against the exact ones.
    stats = []
    by_name = {c.get("name"): c for c in health.get("channels", [])}
    for ch in sums["channels"]:
        mean, var = ExactStats(ch)
        h = by_name.get(ch["name"], {})
        rel_mean, rel_var = RelDiff(h.get("mean"), mean), RelDiff(h.get("variance"), var)
        stats.append({"name": ch["name"], "count_fed": int(ch["count"]), "count_health": h.get("count"),
                      "sum": ch["sum"], "sum_squares": ch["sum_squares"],
                      "exact_mean": float(mean), "health_mean": h.get("mean"), "rel_err_mean": rel_mean,
                      "exact_variance": float(var), "health_variance": h.get("variance"), "rel_err_variance": rel_var,
                      "health_min": h.get("min"), "health_max": h.get("max")})
        if health:
            if h.get("count") != int(ch["count"]):
                problems.append(f"channel {ch['name']}: count {h.get('count')}, fed {ch['count']}")
            if not rel_mean <= REL_TOL:
                problems.append(f"channel {ch['name']}: mean {h.get('mean')} vs exact {float(mean)!r}: rel {rel_mean:.3g} > {REL_TOL}")
            if not rel_var <= REL_TOL:
                problems.append(f"channel {ch['name']}: variance {h.get('variance')} vs exact {float(var)!r}: "
                                f"rel {rel_var:.3g} > {REL_TOL}")

    rss, rss_problem = RssSummary(sampler.samples, wall)
    rss["vmhwm_kib"] = sampler.hwm_kib
    # (ru_maxrss is not reported: it includes the forked Python parent's pages before the exec.)
    rss["health_memory"] = health.get("memory")
    if rss_problem:
        problems.append(rss_problem)

    cpu_s = (rusage.ru_utime + rusage.ru_stime) if rusage else None
    return {
        "what": "underfoot stream soak: simulated foot-force walk, exact statistics, flat memory",
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "machine": bench_common.Machine(),
        "load_average": {"start": load_start, "end": load_end},
        "command": {"feed": feed_cmd, "stream": stream_cmd},
        "framing": args.framing, "rows_per_frame": args.rows_per_frame if args.framing == "binary" else None,
        "samples": fed, "bytes": sums.get("bytes"), "frames_or_lines": sums.get("frames", sums.get("lines")),
        "wall_s": wall, "samples_per_s": fed / wall if wall > 0 else None,
        "stream_cpu_s": cpu_s,
        # On a shared machine the stream may not get a whole core: samples per CPU second of the stream.
        "samples_per_cpu_s": fed / cpu_s if cpu_s else None,
        "health_uptime_s": health.get("uptime_s"),
        "feeder": {"alone_to_dev_null": alone, "in_soak_wall_s": sums.get("wall_s"),
                   "in_soak_samples_per_s": sums.get("samples_per_s"), "walk_samples": sums.get("walk_samples"),
                   "walk_cycles": sums.get("walk_cycles")},
        "strides": {"health": rec.get("strides"), "stdout_lines": counter.lines, "stdout_bytes": counter.bytes,
                    "resets": rec.get("resets"), "labels": dict(sorted(counter.labels.items())),
                    "samples_per_stride": fed / counter.lines if counter.lines else None,
                    "first_line": counter.first, "last_line": counter.last},
        "rss": rss,
        "channels": stats,
        "rel_tol": REL_TOL,
        "max_rel_err": max(max(c["rel_err_mean"], c["rel_err_variance"]) for c in stats),
        "sigusr1": usr1,
        "health": health,
        "problems": problems,
    }


def PrintSummary(r):
    """A short summary of the result on stdout."""
    print(f"stream soak ({r['framing']}): {r['samples']} samples in {r['wall_s']:.2f} s = "
          f"{r['samples_per_s']:.3g} samples/s (stream CPU {r['stream_cpu_s']:.2f} s = {r['samples_per_cpu_s']:.3g} "
          f"samples per CPU s; feeder alone "
          f"{r['feeder']['alone_to_dev_null']['samples_per_s']:.3g} samples/s)")
    print(f"  strides: {r['strides']['health']} (health), {r['strides']['stdout_lines']} JSON lines; "
          f"labels {r['strides']['labels']}")
    for c in r["channels"]:
        print(f"  {c['name']:5s}: mean {c['exact_mean']:.9f} rel err {c['rel_err_mean']:.2e}; "
              f"variance {c['exact_variance']:.6f} rel err {c['rel_err_variance']:.2e}")
    m = r["rss"]
    print(f"  VmRSS: {m.get('samples')} samples, first {m.get('first_kib')} KiB, at 10 % {m.get('at_10pct_kib')} KiB, "
          f"max after {m.get('max_after_10pct_kib')} KiB (growth {m.get('growth_after_10pct_kib')} KiB), "
          f"VmHWM {m.get('vmhwm_kib')} KiB")
    u = r["sigusr1"]
    print(f"  SIGUSR1: {u['sent']} sent, {u['health_lines']} health lines on stderr")
    print("  result: " + ("PASS" if not r["problems"] else "FAIL: " + "; ".join(r["problems"])))


def main():
    """Command line; returns the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build-dir", default="build/release")
    ap.add_argument("--samples", help=f"samples to feed (default {FULL_SAMPLES}, smoke {SMOKE_SAMPLES}); 1e8 syntax")
    ap.add_argument("--framing", choices=("binary", "text"), default="binary")
    ap.add_argument("--rows-per-frame", type=int, default=8, help="binary: rows per frame (default 8)")
    ap.add_argument("--rss-interval", type=float, help="VmRSS sampling period in s (default 0.5, smoke 0.05)")
    ap.add_argument("--timeout", type=float, help="stop the stream after this many s (default 60 + samples / 2e5)")
    ap.add_argument("--usr1-interval", type=float, help="SIGUSR1 period in s (default 5, smoke 0.1)")
    ap.add_argument("--out", help="result JSON (default bench/results/stream_soak.json; smoke: <build-dir>/stream_soak_smoke.json)")
    ap.add_argument("--keep-dir", help="keep the model, health and sums files in this folder")
    ap.add_argument("--smoke", action="store_true", help=f"CI run: {SMOKE_SAMPLES} samples")
    args = ap.parse_args()
    if args.samples is None:
        args.samples = SMOKE_SAMPLES if args.smoke else FULL_SAMPLES
    if args.rss_interval is None:
        args.rss_interval = 0.05 if args.smoke else 0.5
    if args.usr1_interval is None:
        args.usr1_interval = 0.1 if args.smoke else 5.0
    if args.out is None:
        args.out = (str(pathlib.Path(args.build_dir) / "stream_soak_smoke.json") if args.smoke
                    else str(ROOT / "bench" / "results" / "stream_soak.json"))
    try:
        cli, feed = FindTools(args.build_dir)
        with tempfile.TemporaryDirectory(prefix="stream_soak_") as tmp:
            work = pathlib.Path(args.keep_dir) if args.keep_dir else pathlib.Path(tmp)
            work.mkdir(parents=True, exist_ok=True)
            result = Soak(args, cli, feed, work)
    except SoakError as e:
        Log(f"error: {e}")
        return 2
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    PrintSummary(result)
    print(f"wrote {out}")
    nproc = result["machine"]["nproc"]
    if max(result["load_average"]["start"][0], result["load_average"]["end"][0]) > nproc:
        print(f"WARNING: load average {result['load_average']['start'][0]:.1f} / {result['load_average']['end'][0]:.1f} "
              f"on {nproc} CPUs: the machine was busy, the throughput is not representative")
    return 1 if result["problems"] else 0


if __name__ == "__main__":
    sys.exit(main())
