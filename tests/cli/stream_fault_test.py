#!/usr/bin/python3
"""`underfoot stream --framing binary` as a long-running service under faults, through a socat pty.

A foot_force model is trained on a simulated walk; 10^6 (left,right) samples (the simulated test
walk, all surfaces in order, tiled) are sent as binary frames (src/core/include/underfoot/core/
sample_frames.hpp: 2 rows per frame by default, sequence numbers 0, 2, 4, ...) into one end of a socat pty
pair while `underfoot stream -i <other end> --framing binary --health H -q` reads the other end:

  * paced: a nominal rate with bursts at 10x that rate (every 2 s, 0.2 s of burst);
  * damaged: 1 % of the bytes (seeded random positions) are replaced by a byte that differs from
    the original, spread uniformly over the stream (about 1 frame in 5 damaged; the service bridges
    short gaps, docs/stream.md); `--noise episodes` puts it into 50-frame noise episodes instead;
  * unplugged: in the middle the writer stops, the service drains, socat is killed (the pty goes
    away), restarted ~1 s later with the same link names and the stream continues with the next
    frame (nothing is lost on purpose; the frames around the cut carry no damage, so no partial
    frame is cut either);
  * the first, the middle and the last 100 frames carry no damage, so that the first and the last
    sequence numbers are observed.

The expected counters come from this script's own model of the documented decoder and sequence
tracker (written from the format description, not from project code), run on the exact bytes sent:
frames == intact frames, samples == rows per frame * intact frames, missed_samples == rows of damaged frames,
gaps == runs of damaged frames, discarded bytes / bad checksums / bad headers / cut frames as the
documented resynchronisation yields, the three identities of the health JSON, connects >= 2,
disconnects >= 1, recognitions before and after the reconnect, SIGUSR1 health lines, exit status 0
after SIGTERM with the health file written, and resident memory growth < 1 MiB after the first
10 % of the run (VmRSS from /proc).

Usage: /usr/bin/python3 tests/cli/stream_fault_test.py <path-to-underfoot> [options]
       (tests/cli/stream_fault_test.sh wraps it for ctest; exit 77 = skip, socat missing)
       --check-harness runs the whole scenario against a small Python model of the service built
       into this file (the harness's own check; the real binary is still used to simulate/train).
"""
import argparse
import csv
import json
import os
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import termios
import threading
import time
import tty
import zlib

import numpy as np

# ---- The frame format (src/core/include/underfoot/core/sample_frames.hpp) ----------------------------------
SYNC0, SYNC1, TYPE_INT16_ROWS = 0xA5, 0x5A, 0x01
HEADER_BYTES, CRC_BYTES, MAX_CHANNELS, MAX_PAYLOAD = 9, 4, 16, 240
CHANNELS = 2            # foot_force: left, right
ROWS_PER_FRAME = 2      # set by --rows-per-frame (set_rows_per_frame)
PAYLOAD = 2 * CHANNELS * ROWS_PER_FRAME
FRAME_BYTES = HEADER_BYTES + PAYLOAD + CRC_BYTES   # 21 for 2 rows


def set_rows_per_frame(rows):
    global ROWS_PER_FRAME, PAYLOAD, FRAME_BYTES
    ROWS_PER_FRAME = rows
    PAYLOAD = 2 * CHANNELS * ROWS_PER_FRAME
    FRAME_BYTES = HEADER_BYTES + PAYLOAD + CRC_BYTES
ADC_MAX = 1023


def encode_frames(samples):
    """samples: int array (N, CHANNELS), N a multiple of ROWS_PER_FRAME. Returns (bytes, frames)."""
    n = samples.shape[0]
    assert n % ROWS_PER_FRAME == 0
    frames = n // ROWS_PER_FRAME
    body = np.zeros((frames, HEADER_BYTES + PAYLOAD), dtype=np.uint8)
    body[:, 0], body[:, 1], body[:, 2], body[:, 3], body[:, 4] = SYNC0, SYNC1, TYPE_INT16_ROWS, CHANNELS, PAYLOAD
    seq = (np.arange(frames, dtype=np.uint64) * ROWS_PER_FRAME).astype('<u4')
    body[:, 5:9] = seq.view(np.uint8).reshape(frames, 4)
    body[:, 9:] = samples.astype('<i2').reshape(frames, ROWS_PER_FRAME * CHANNELS).view(np.uint8)
    crc = np.fromiter((zlib.crc32(row[2:].tobytes()) for row in body), dtype='<u4', count=frames)
    out = np.concatenate([body, crc.view(np.uint8).reshape(frames, 4)], axis=1)
    return bytearray(out.tobytes()), frames


class RefDecoder:
    """The documented decoder: resynchronises on A5 5A, a bad header or checksum drops only the
    first sync byte and rescans; keeps at most one frame pending. Push is chunking-invariant."""

    def __init__(self):
        self.buf = bytearray()
        self.c = dict(bytes=0, frames=0, frame_bytes=0, discarded_bytes=0, bad_headers=0, bad_checksums=0, cut=0)

    def push(self, data, on_frame):
        c = self.c
        c['bytes'] += len(data)
        buf = self.buf
        buf += data
        p, n = 0, len(buf)
        while p < n:
            if buf[p] != SYNC0:
                q = buf.find(b'\xa5', p)
                q = n if q < 0 else q
                c['discarded_bytes'] += q - p
                p = q
                continue
            if n - p < 2:
                break
            if buf[p + 1] != SYNC1:
                c['discarded_bytes'] += 1
                p += 1
                continue
            if n - p < 5:
                break
            ch, length = buf[p + 3], buf[p + 4]
            if (buf[p + 2] != TYPE_INT16_ROWS or ch == 0 or ch > MAX_CHANNELS or length == 0 or length > MAX_PAYLOAD
                    or length % (2 * ch)):
                c['bad_headers'] += 1
                c['discarded_bytes'] += 1
                p += 1
                continue
            total = HEADER_BYTES + length + CRC_BYTES
            if n - p < total:
                break
            stored = int.from_bytes(buf[p + HEADER_BYTES + length:p + total], 'little')
            if zlib.crc32(buf[p + 2:p + HEADER_BYTES + length]) != stored:
                c['bad_checksums'] += 1
                c['discarded_bytes'] += 1
                p += 1
                continue
            c['frames'] += 1
            c['frame_bytes'] += total
            on_frame(int.from_bytes(buf[p + 5:p + 9], 'little'), ch, buf[p + HEADER_BYTES:p + HEADER_BYTES + length])
            p += total
        del buf[:p]

    def reset(self):
        if self.buf:
            self.c['cut'] += 1
        self.c['discarded_bytes'] += len(self.buf)
        self.buf.clear()

    @property
    def pending(self):
        return len(self.buf)


class RefTracker:
    """The documented sequence tracker (uint32, wrapping): a jump forward < 2^31 is a gap, the same
    start as the previous accepted rows is repeated, anything else behind is late."""

    def __init__(self):
        self.started = False
        self.expected = self.last_start = 0
        self.first = None
        self.c = dict(accepted=0, missed=0, gaps=0, repeated=0, late=0)

    def offer(self, seq, rows):
        c = self.c
        if not self.started:
            self.started, self.first = True, seq
            return self._accept(seq, rows, 0)
        ahead = (seq - self.expected) & 0xFFFFFFFF
        if ahead == 0:
            return self._accept(seq, rows, 0)
        if ahead < 0x80000000:
            c['gaps'] += 1
            return self._accept(seq, rows, ahead)
        if seq == self.last_start:
            c['repeated'] += 1
            return 'repeated'
        c['late'] += 1
        return 'late'

    def _accept(self, seq, rows, missed):
        self.c['missed'] += missed
        self.c['accepted'] += rows
        self.last_start = seq
        self.expected = (seq + rows) & 0xFFFFFFFF
        return 'gap' if missed else 'in_order'


# ---- The stream: samples, frames, damage ------------------------------------------------------------
def load_test_walk(walk_csv):
    rows = []
    with open(walk_csv, newline='') as f:
        r = csv.reader(f)
        header = next(r)
        il, ir, it = header.index('left'), header.index('right'), header.index('trial')
        for row in r:
            if row[it] == '1':
                rows.append((int(row[il]), int(row[ir])))
    return np.array(rows, dtype=np.int64)


def build_stream(walk, n_samples, garbage_fraction, seed, noise, protect, pause_frame):
    """Returns dict: data (bytearray, damaged), frames, intact (bool per frame), positions."""
    reps = -(-n_samples // len(walk))
    samples = np.tile(walk, (reps, 1))[:n_samples]
    assert samples.min() >= 0 and samples.max() <= ADC_MAX, 'simulated samples outside 0..1023'
    data, frames = encode_frames(samples)
    clean = bytes(data)
    rng = np.random.default_rng(seed)
    protected = np.zeros(frames, dtype=bool)
    protected[:protect] = True
    protected[frames - protect:] = True
    protected[max(0, pause_frame - protect):pause_frame + protect] = True
    if noise == 'episodes':
        block, episode = 250, 50
        noisy = np.zeros(frames, dtype=bool)
        for start in range(0, frames, block):
            length = min(block, frames - start)
            off = int(rng.integers(0, max(1, length - episode + 1)))
            noisy[start + off:start + min(length, off + episode)] = True
        candidate_frames = noisy & ~protected
    else:
        candidate_frames = ~protected
    candidates = (np.flatnonzero(candidate_frames)[:, None] * FRAME_BYTES + np.arange(FRAME_BYTES)).ravel()
    n_garbage = int(round(garbage_fraction * len(data)))
    assert n_garbage <= len(candidates), 'not enough candidate bytes for the damage'
    positions = np.sort(rng.choice(candidates, size=n_garbage, replace=False))
    xor = rng.integers(1, 256, size=n_garbage, dtype=np.uint8)
    arr = np.frombuffer(data, dtype=np.uint8).copy()
    arr[positions] ^= xor
    data = bytearray(arr.tobytes())
    damaged = np.zeros(frames, dtype=bool)
    damaged[positions // FRAME_BYTES] = True
    return dict(data=data, clean=clean, frames=frames, intact=~damaged, positions=positions, samples=samples)


def expected_counters(stream, pause_frame):
    """Runs the reference decoder + tracker on the bytes as the service gets them (a decoder reset
    at the disconnect); checks the bookkeeping of intact frames; returns the expected counters."""
    data, frames, intact = stream['data'], stream['frames'], stream['intact']
    dec, trk = RefDecoder(), RefTracker()
    seen = []

    def on_frame(seq, ch, payload):
        seen.append(seq)
        trk.offer(seq, len(payload) // (2 * ch))
        vals = np.frombuffer(bytes(payload), dtype='<i2')
        assert vals.min() >= 0 and vals.max() <= ADC_MAX

    cut_at = pause_frame * FRAME_BYTES
    dec.push(data[:cut_at], on_frame)
    pending_at_cut = dec.pending
    dec.reset()
    dec.push(data[cut_at:], on_frame)
    intact_seqs = (np.flatnonzero(intact) * ROWS_PER_FRAME).tolist()
    # A damaged frame must never decode (CRC-32 catches any burst <= 32 bits) and no garbage may
    # fake one: the decoded frames are exactly the intact ones, in order.
    assert seen == intact_seqs, 'generator: decoded frames differ from the intact frames (change --seed)'
    first, last = np.flatnonzero(intact)[[0, -1]]
    assert first == 0 and last == frames - 1, 'generator: first/last frame damaged'
    runs = int(np.count_nonzero(np.diff(intact.astype(np.int8)) == -1))  # intact -> damaged transitions
    n_intact = int(intact.sum())
    e = dict(dec.c)
    e.update(pending=dec.pending, pending_at_cut=pending_at_cut, intact=n_intact, damaged=frames - n_intact,
             accepted=trk.c['accepted'], missed=trk.c['missed'], gaps=trk.c['gaps'], repeated=trk.c['repeated'],
             late=trk.c['late'], runs=runs, seq_span=frames * ROWS_PER_FRAME)
    assert e['accepted'] == ROWS_PER_FRAME * n_intact
    assert e['missed'] == ROWS_PER_FRAME * (frames - n_intact)
    assert e['gaps'] == runs
    assert e['bytes'] == e['frame_bytes'] + e['discarded_bytes'] + e['pending']
    assert e['frame_bytes'] == FRAME_BYTES * n_intact
    # The segment before the cut ends clean: nothing pending, nothing cut.
    assert pending_at_cut == 0 and e['cut'] == 0 and e['pending'] == 0
    # Expected values at the mid-run drain (before the disconnect).
    mid_intact = int(intact[:pause_frame].sum())
    e['mid'] = dict(frames=mid_intact, samples=ROWS_PER_FRAME * mid_intact,
                    missed=ROWS_PER_FRAME * (pause_frame - mid_intact), bytes=cut_at)
    return e


class Pacer:
    """Frames allowed by writer time t: nominal rate, bursts of burst_factor x for burst_s every period_s."""

    def __init__(self, rate_sps, burst_factor, period_s, burst_s):
        self.rn = rate_sps / ROWS_PER_FRAME
        self.rb = self.rn * burst_factor
        self.period, self.burst = period_s, burst_s
        self.per_period = burst_s * self.rb + (period_s - burst_s) * self.rn

    def frames_by(self, t):
        k, r = divmod(t, self.period)
        return k * self.per_period + min(r, self.burst) * self.rb + max(0.0, r - self.burst) * self.rn

    def in_burst(self, t):
        return (t % self.period) < self.burst


# ---- Harness -----------------------------------------------------------------------------------------
class Failure(Exception):
    pass


def read_rss_kib(pid):
    try:
        with open(f'/proc/{pid}/status') as f:
            for line in f:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


class StderrWatcher:
    """Follows the service's stderr file: health JSON lines and anything else."""

    def __init__(self, path):
        self.path, self.offset, self.rest = path, 0, b''
        self.health, self.other = [], []

    def refresh(self):
        with open(self.path, 'rb') as f:
            f.seek(self.offset)
            chunk = f.read()
        self.offset += len(chunk)
        lines = (self.rest + chunk).split(b'\n')
        self.rest = lines.pop()
        for raw in lines:
            text = raw.decode('utf-8', 'replace').strip()
            if not text:
                continue
            try:
                obj = json.loads(text)
            except ValueError:
                obj = None
            if isinstance(obj, dict) and obj.get('type') == 'health':
                self.health.append(obj)
            else:
                self.other.append(text)


def count_complete_lines(path):
    with open(path, 'rb') as f:
        return f.read().count(b'\n')


class Scenario:
    def __init__(self, args, work):
        self.a, self.w = args, work
        self.socat = None
        self.socat_runs = 0
        self.proc = None
        self.fd = None
        self.link_dev = os.path.join(work, 'dev_sensor')    # the writer's end
        self.link_host = os.path.join(work, 'dev_host')     # the service's end
        self.health_path = os.path.join(work, 'health.json')
        self.out_path = os.path.join(work, 'out.jsonl')
        self.err_path = os.path.join(work, 'stream.err')
        self.usr1_sent = 0
        self.rss = []               # (t, frames written, VmRSS KiB)
        self.frames_written = 0
        self.stop_sampler = False
        self.write_log = []         # (writer time, bytes written so far)
        self.events = []

    # -- processes
    def start_socat(self):
        self.socat_runs += 1
        log = open(os.path.join(self.w, f'socat{self.socat_runs}.log'), 'wb')
        self.socat = subprocess.Popen(['socat', '-d', '-d', f'pty,raw,echo=0,link={self.link_dev}',
                                       f'pty,raw,echo=0,link={self.link_host}'], stdout=log, stderr=log)
        log.close()
        deadline = time.monotonic() + 5
        while not (os.path.exists(self.link_dev) and os.path.exists(self.link_host)):
            if self.socat.poll() is not None:
                raise Failure(f'socat: exited early with status {self.socat.returncode} (socat{self.socat_runs}.log)')
            if time.monotonic() > deadline:
                raise Failure('socat: did not create both pty links within 5 s')
            time.sleep(0.02)

    def stop_socat(self):
        self.socat.terminate()
        try:
            self.socat.wait(5)
        except subprocess.TimeoutExpired:
            self.socat.kill()
            self.socat.wait()
        deadline = time.monotonic() + 2
        while (os.path.lexists(self.link_dev) or os.path.lexists(self.link_host)) and time.monotonic() < deadline:
            time.sleep(0.02)

    def open_writer(self):
        self.fd = os.open(self.link_dev, os.O_WRONLY | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(self.fd, termios.TCSANOW)   # no output processing: bytes go through unchanged

    def close_writer(self):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None

    def alive(self):
        if self.proc.poll() is not None:
            raise Failure(f'service: exited during the run with status {self.proc.returncode}')

    # -- health
    def health_now(self, why, timeout=5.0):
        """SIGUSR1, then waits for the new health line on stderr (one request at a time, so that
        no two signals can merge)."""
        self.alive()
        self.watch.refresh()
        before = len(self.watch.health)
        os.kill(self.proc.pid, signal.SIGUSR1)
        self.usr1_sent += 1
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            time.sleep(0.02)
            self.watch.refresh()
            if len(self.watch.health) > before:
                return self.watch.health[-1]
            self.alive()
        raise Failure(f'SIGUSR1: no health JSON line on stderr within {timeout:.0f} s ({why})')

    def wait_health(self, why, cond, timeout):
        deadline = time.monotonic() + timeout
        h = None
        while time.monotonic() < deadline:
            h = self.health_now(why)
            if cond(h):
                return h
            time.sleep(0.2)
        raise Failure(f'{why}: not reached within {timeout:.0f} s; last health: {json.dumps(h)}')

    # -- memory sampler
    def sampler(self):
        t0 = time.monotonic()
        while not self.stop_sampler:
            kib = read_rss_kib(self.proc.pid)
            if kib is not None:
                self.rss.append((time.monotonic() - t0, self.frames_written, kib))
            time.sleep(0.05)

    # -- writer
    def write_frames(self, data, a, b, pacer, clock, hooks):
        mv = memoryview(data)
        pos, end = a * FRAME_BYTES, b * FRAME_BYTES
        last_progress = time.monotonic()
        while pos < end:
            t = clock()
            allowed = min(end, int(pacer.frames_by(t)) * FRAME_BYTES)
            if allowed <= pos:
                time.sleep(0.004)
                continue
            try:
                n = os.write(self.fd, mv[pos:allowed])
            except BlockingIOError:
                n = 0
            if n:
                pos += n
                last_progress = time.monotonic()
                self.frames_written = pos // FRAME_BYTES
                self.write_log.append((t, pos))
                while hooks and self.frames_written >= hooks[0][0]:
                    hooks.pop(0)[1]()
            else:
                select.select([], [self.fd], [], 0.05)
                self.alive()
                if time.monotonic() - last_progress > self.a.stall_s:
                    raise Failure(f'writer: no byte accepted for {self.a.stall_s:.0f} s at frame {pos // FRAME_BYTES} '
                                  '(the service stopped reading?)')
        return pos


def mock_service(argv):
    """A small model of the service (the contract in the brief), for --check-harness only."""
    p = argparse.ArgumentParser()
    p.add_argument('cmd')
    p.add_argument('-m')
    p.add_argument('-i')
    p.add_argument('--framing')
    p.add_argument('--health')
    p.add_argument('--reconnect-ms', type=int, default=200)
    p.add_argument('-q', action='store_true')
    a = p.parse_args(argv)
    flags = dict(usr1=False, stop=False)
    signal.signal(signal.SIGUSR1, lambda *_: flags.__setitem__('usr1', True))
    signal.signal(signal.SIGTERM, lambda *_: flags.__setitem__('stop', True))
    signal.signal(signal.SIGINT, lambda *_: flags.__setitem__('stop', True))
    t0 = time.monotonic()
    dec, trk = RefDecoder(), RefTracker()
    k = dict(frame_rows=0, samples=0, out_of_range=0, dropped_rows=0, connects=0, disconnects=0, strides=0, lines=0)
    since = [0]

    def on_frame(seq, ch, payload):
        rows = len(payload) // (2 * ch)
        k['frame_rows'] += rows
        if trk.offer(seq, rows) in ('repeated', 'late'):
            k['dropped_rows'] += rows
            return
        for r in range(rows):
            k['samples'] += 1
            since[0] += 1
            if since[0] == 76:
                since[0] = 0
                k['strides'] += 1
                k['lines'] += 1
                sys.stdout.write(json.dumps(dict(stride=k['strides'], sample=seq + r, label='x',
                                                 probabilities=dict(x=1.0))) + '\n')
                sys.stdout.flush()

    def health():
        c = dec.c
        rss = read_rss_kib(os.getpid())
        return json.dumps(dict(type='health', uptime_s=round(time.monotonic() - t0, 3), input=dict(
            bytes=c['bytes'], frames=c['frames'], frame_rows=k['frame_rows'], frame_bytes=c['frame_bytes'],
            discarded_bytes=c['discarded_bytes'], pending_bytes=dec.pending, bad_checksums=c['bad_checksums'],
            bad_headers=c['bad_headers'], cut=c['cut'], samples=k['samples'], out_of_range=k['out_of_range'],
            dropped_rows=k['dropped_rows'], gaps=trk.c['gaps'], missed_samples=trk.c['missed'],
            repeated=trk.c['repeated'], late=trk.c['late'], connects=k['connects'], disconnects=k['disconnects']),
            recognizer=dict(strides=k['strides'], resets=0), output=dict(lines=k['lines']), channels=['left', 'right'],
            memory=dict(rss_kib=rss, peak_rss_kib=rss)))

    def open_dev():
        fd = os.open(a.i, os.O_RDONLY | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(fd, termios.TCSANOW)
        k['connects'] += 1
        return fd

    fd = open_dev()
    while not flags['stop']:
        if flags['usr1']:
            flags['usr1'] = False
            sys.stderr.write(health() + '\n')
            sys.stderr.flush()
        if fd is None:
            time.sleep(a.reconnect_ms / 1000)
            try:
                fd = open_dev()
            except OSError:
                pass
            continue
        try:
            r, _, _ = select.select([fd], [], [], 0.1)
        except InterruptedError:
            continue
        if not r:
            continue
        try:
            chunk = os.read(fd, 65536)
        except BlockingIOError:
            continue
        except OSError:
            chunk = b''
        if not chunk:
            os.close(fd)
            fd = None
            dec.reset()
            k['disconnects'] += 1
            continue
        dec.push(chunk, on_frame)
    with open(a.health, 'w') as f:
        f.write(health() + '\n')
    return 0


def run(args):
    U = os.path.realpath(args.underfoot)
    if not os.access(U, os.X_OK):
        raise Failure(f'{U} is not an executable')
    service = ([sys.executable, os.path.realpath(__file__), '--as-mock-service'] if args.check_harness else [U])
    work = tempfile.mkdtemp(prefix='stream_fault.')
    sc = Scenario(args, work)
    checks = []      # (name, ok, detail)

    def check(name, ok, detail):
        checks.append((name, bool(ok), detail))
        print(f"   {'ok  ' if ok else 'FAIL'} {name}: {detail}", flush=True)

    try:
        print('== 1. simulate a walk, train a foot_force model, build the stream', flush=True)
        walk_csv, model = os.path.join(work, 'walk.csv'), os.path.join(work, 'm.model')
        for cmd in ([U, 'simulate', '-q', 'foot_force', '-o', walk_csv], [U, 'train', '-q', '-i', walk_csv, '-o', model]):
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                raise Failure(f"setup: {' '.join(cmd[1:3])} exited {r.returncode}: {r.stderr.strip()[-500:]}")
        if '5 surfaces' not in r.stdout:
            raise Failure(f'setup: unexpected train summary: {r.stdout.strip()}')
        walk = load_test_walk(walk_csv)
        frames_total = args.samples // ROWS_PER_FRAME
        pause_frame = frames_total // 2
        t = time.monotonic()
        st = build_stream(walk, frames_total * ROWS_PER_FRAME, args.garbage, args.seed, args.noise, args.protect,
                          pause_frame)
        try:
            exp = expected_counters(st, pause_frame)
        except AssertionError as e:
            raise Failure(f'test generator bookkeeping: {e}') from e
        data = st['data']
        print(f"   test walk: {len(walk)} samples (all surfaces, in order), tiled to {frames_total * ROWS_PER_FRAME} "
              f"samples = {frames_total} frames x {FRAME_BYTES} bytes = {len(data)} bytes")
        print(f"   damage ({args.noise}, seed {args.seed}): {len(st['positions'])} bytes replaced "
              f"({100 * len(st['positions']) / len(data):.2f} %), {exp['damaged']} frames damaged in {exp['runs']} runs, "
              f"{exp['intact']} intact; reference decoder: {exp['bad_checksums']} bad checksums, "
              f"{exp['bad_headers']} bad headers, {exp['discarded_bytes']} discarded bytes "
              f"({time.monotonic() - t:.1f} s to build and check)", flush=True)

        print('\n== 2. socat pty pair, start the service', flush=True)
        sc.start_socat()
        host_pts = os.path.realpath(sc.link_host)
        cmd = service + ['stream', '-m', model, '-i', sc.link_host, '--framing', 'binary', '--health', sc.health_path, '-q']
        print('   ' + ' '.join(cmd))
        with open(sc.out_path, 'wb') as out, open(sc.err_path, 'wb') as err:
            sc.proc = subprocess.Popen(cmd, stdout=out, stderr=err, stdin=subprocess.DEVNULL)
        sc.watch = StderrWatcher(sc.err_path)
        deadline = time.monotonic() + 15
        opened = False
        while not opened:
            sc.alive()
            if time.monotonic() > deadline:
                raise Failure(f'service: did not open {host_pts} within 15 s')
            try:
                opened = any(os.readlink(f'/proc/{sc.proc.pid}/fd/{fd}') == host_pts
                             for fd in os.listdir(f'/proc/{sc.proc.pid}/fd'))
            except OSError:
                pass
            time.sleep(0.05)
        time.sleep(0.3)   # signal handlers are in place once the device is open (and then some)
        h = sc.health_now('after start')
        check('start: connects == 1', h['input']['connects'] == 1, f"connects {h['input']['connects']}")
        threading.Thread(target=sc.sampler, daemon=True).start()

        print(f"\n== 3. write frames 0..{pause_frame - 1}: {args.rate} samples/s, bursts of {args.burst_factor}x for "
              f"{args.burst_s} s every {args.period_s} s", flush=True)
        pacer = Pacer(args.rate, args.burst_factor, args.period_s, args.burst_s)
        paused = [0.0]
        t_start = time.monotonic()
        clock = lambda: time.monotonic() - t_start - paused[0]  # noqa: E731

        def usr1_probe(name):
            def f():
                h = sc.health_now(name)
                sc.events.append((name, h))
            return f

        hooks = [(frames_total // 4, usr1_probe('25 % of the frames written')),
                 (frames_total * 3 // 4, usr1_probe('75 % of the frames written'))]
        sc.open_writer()
        sc.write_frames(data, 0, pause_frame, pacer, clock, [x for x in hooks if x[0] <= pause_frame])
        t_pause = time.monotonic()

        print('\n== 4. drain, unplug (kill socat), replug, continue', flush=True)
        h = sc.wait_health('drain before the disconnect', lambda h: h['input']['bytes'] >= exp['mid']['bytes'], 30)
        time.sleep(0.3)
        h = sc.health_now('drained')
        lines_before = count_complete_lines(sc.out_path)
        i = h['input']
        m = exp['mid']
        check('mid-run: bytes', i['bytes'] == m['bytes'], f"{i['bytes']} (sent {m['bytes']})")
        check('mid-run: frames == intact frames sent', i['frames'] == m['frames'], f"{i['frames']} (expected {m['frames']})")
        check('mid-run: samples', i['samples'] == m['samples'], f"{i['samples']} (expected {m['samples']})")
        check('mid-run: missed_samples', i['missed_samples'] == m['missed'],
              f"{i['missed_samples']} (expected {m['missed']})")
        check('mid-run: pending_bytes == 0', i['pending_bytes'] == 0, f"{i['pending_bytes']}")
        check('mid-run: output.lines == lines on stdout (flushed per line)', h['output']['lines'] == lines_before,
              f"health {h['output']['lines']}, file {lines_before}")
        sc.stop_socat()
        sc.close_writer()
        t_unplug = time.monotonic()
        h = sc.wait_health('service notices the disconnect', lambda h: h['input']['disconnects'] >= 1, 10)
        print(f"   socat killed; service saw the disconnect after {time.monotonic() - t_unplug:.2f} s "
              f"(disconnects {h['input']['disconnects']}, cut {h['input']['cut']})", flush=True)
        time.sleep(1.0)
        sc.start_socat()
        t_replug = time.monotonic()
        h = sc.wait_health('service reconnects', lambda h: h['input']['connects'] >= 2, 15)
        print(f"   socat restarted ({os.path.realpath(sc.link_host)}); service reconnected after "
              f"{time.monotonic() - t_replug:.2f} s (connects {h['input']['connects']})", flush=True)
        sc.open_writer()
        paused[0] += time.monotonic() - t_pause

        print(f'\n== 5. write frames {pause_frame}..{frames_total - 1}', flush=True)
        sc.write_frames(data, pause_frame, frames_total, pacer, clock, [x for x in hooks if x[0] > pause_frame])
        write_s = clock()
        h = sc.wait_health('drain at the end', lambda h: h['input']['bytes'] >= len(data), 60)
        time.sleep(0.3)
        last_usr1 = sc.health_now('drained at the end')
        sc.stop_sampler = True
        sc.proc.send_signal(signal.SIGTERM)
        try:
            rc = sc.proc.wait(20)
        except subprocess.TimeoutExpired:
            raise Failure('SIGTERM: the service did not exit within 20 s')
        sc.watch.refresh()

        print('\n== 6. checks', flush=True)
        check('exit status 0 after SIGTERM', rc == 0, f'status {rc}')
        try:
            with open(sc.health_path) as f:
                hf = json.loads(f.read())
            ok = hf.get('type') == 'health'
        except (OSError, ValueError) as e:
            hf, ok = None, False
            check('health file written', False, f'{sc.health_path}: {e}')
        if hf is None:
            raise Failure('no health file to check')
        check('health file written', ok, f"type {hf.get('type')!r}")
        i = hf['input']
        n_int, n_dam = exp['intact'], exp['damaged']
        check('input.bytes == bytes sent', i['bytes'] == len(data), f"{i['bytes']} (sent {len(data)})")
        check('input.frames == intact frames sent', i['frames'] == n_int, f"{i['frames']} (expected {n_int})")
        check('input.frame_rows == rows per frame * intact frames', i['frame_rows'] == ROWS_PER_FRAME * n_int, f"{i['frame_rows']} (expected {ROWS_PER_FRAME * n_int})")
        check('input.frame_bytes == frame size * intact frames', i['frame_bytes'] == exp['frame_bytes'],
              f"{i['frame_bytes']} (expected {exp['frame_bytes']})")
        check('input.samples == rows per frame * intact frames', i['samples'] == ROWS_PER_FRAME * n_int, f"{i['samples']} (expected {ROWS_PER_FRAME * n_int})")
        check('input.out_of_range == 0', i['out_of_range'] == 0, f"{i['out_of_range']}")
        check('input.missed_samples == rows of damaged frames', i['missed_samples'] == ROWS_PER_FRAME * n_dam,
              f"{i['missed_samples']} (expected {ROWS_PER_FRAME * n_dam})")
        check('input.gaps == runs of damaged frames', i['gaps'] == exp['runs'], f"{i['gaps']} (expected {exp['runs']})")
        check('input.dropped_rows, repeated, late == 0', (i['dropped_rows'], i['repeated'], i['late']) == (0, 0, 0),
              f"{i['dropped_rows']}, {i['repeated']}, {i['late']}")
        check('input.bad_checksums as the documented resync', i['bad_checksums'] == exp['bad_checksums'],
              f"{i['bad_checksums']} (reference {exp['bad_checksums']})")
        check('input.bad_headers as the documented resync', i['bad_headers'] == exp['bad_headers'],
              f"{i['bad_headers']} (reference {exp['bad_headers']})")
        check('input.discarded_bytes as the documented resync', i['discarded_bytes'] == exp['discarded_bytes'],
              f"{i['discarded_bytes']} (reference {exp['discarded_bytes']})")
        check('input.cut == 0 and pending_bytes == 0 (clean cut, drained)', (i['cut'], i['pending_bytes']) == (0, 0),
              f"cut {i['cut']}, pending {i['pending_bytes']}")
        check('identity bytes == frame_bytes + discarded_bytes + pending_bytes',
              i['bytes'] == i['frame_bytes'] + i['discarded_bytes'] + i['pending_bytes'],
              f"{i['bytes']} vs {i['frame_bytes']} + {i['discarded_bytes']} + {i['pending_bytes']}")
        check('identity frame_rows == samples + out_of_range + dropped_rows',
              i['frame_rows'] == i['samples'] + i['out_of_range'] + i['dropped_rows'],
              f"{i['frame_rows']} vs {i['samples']} + {i['out_of_range']} + {i['dropped_rows']}")
        check('identity samples + out_of_range + missed_samples == last end - first sequence',
              i['samples'] + i['out_of_range'] + i['missed_samples'] == exp['seq_span'],
              f"{i['samples']} + {i['out_of_range']} + {i['missed_samples']} vs {exp['seq_span']} - 0")
        check('input.connects >= 2, disconnects >= 1', i['connects'] >= 2 and i['disconnects'] >= 1,
              f"connects {i['connects']}, disconnects {i['disconnects']}")
        lu = last_usr1['input']
        same = {k: (lu.get(k), i[k]) for k in i if lu.get(k) != i[k]}
        check('health file == last SIGUSR1 health (drained, input counters)', not same, f'differences {same}' if same else
              'equal')
        # recognitions
        recs, bad = [], 0
        with open(sc.out_path) as f:
            for line in f:
                try:
                    r = json.loads(line)
                    if not all(k in r for k in ('stride', 'label', 'probabilities')):
                        bad += 1
                    recs.append(r)
                except ValueError:
                    bad += 1
        check('stdout: every line is a recognition JSON (stride, label, probabilities)', bad == 0 and recs,
              f'{len(recs)} lines, {bad} bad')
        strides = [r.get('stride') for r in recs]
        check('stdout: strides numbered 1..n', strides == list(range(1, len(recs) + 1)),
              f"first {strides[:3]}, last {strides[-3:]}")
        check('output.lines == recognizer.strides == lines on stdout',
              hf['output']['lines'] == hf['recognizer']['strides'] == len(recs),
              f"{hf['output']['lines']}, {hf['recognizer']['strides']}, {len(recs)}")
        after = len(recs) - lines_before
        detail = f'{lines_before} before the disconnect, {after} after the reconnect'
        if recs and all('sample' in r for r in recs):
            s = [r['sample'] for r in recs]
            detail += (f"; 'sample' {s[0]}..{s[lines_before - 1] if lines_before else '-'} | "
                       f"{s[lines_before] if after > 0 else '-'}..{s[-1]} (the cut: sequence {pause_frame * ROWS_PER_FRAME}, "
                       f"{exp['mid']['samples']} samples accepted)")
            check("stdout: 'sample' increases", all(a < b for a, b in zip(s, s[1:])), f'{len(s)} values')
        check('recognitions keep coming: some before and some after the reconnect', lines_before > 0 and after > 0, detail)
        # Damage must cost few strides: at least 80 % of what the undamaged walk holds (total samples
        # over the median stride length), since short gaps are bridged (docs/stream.md).
        lengths = sorted(r['stride_samples'] for r in recs if 'stride_samples' in r)
        possible = args.samples / lengths[len(lengths) // 2] if lengths else float('inf')
        check('strides recognised despite the damage >= 80 % of the undamaged walk\'s', len(recs) >= 0.8 * possible,
              f'{len(recs)} of about {possible:.0f}')
        labels = {}
        for r in recs:
            labels[r.get('label')] = labels.get(r.get('label'), 0) + 1
        print(f'        labels {labels}, recognizer.resets {hf["recognizer"].get("resets")}')
        # SIGUSR1
        check('SIGUSR1: one health line on stderr per signal', len(sc.watch.health) == sc.usr1_sent,
              f'{sc.usr1_sent} signals, {len(sc.watch.health)} health lines')
        if sc.watch.other:
            print(f'        (stderr also has {len(sc.watch.other)} other line(s), e.g. {sc.watch.other[:3]})')
        # memory
        base_i = next((k for k, s in enumerate(sc.rss) if s[1] >= frames_total // 10), None)
        if base_i is None or base_i + 1 >= len(sc.rss):
            check('memory: VmRSS sampled', False, f'{len(sc.rss)} samples')
        else:
            base = sc.rss[base_i][2]
            later = max(s[2] for s in sc.rss[base_i:])
            check('memory: VmRSS growth after the first 10 % < 1 MiB', later - base < 1024,
                  f'{base} KiB at 10 %, max later {later} KiB (+{later - base} KiB, {len(sc.rss)} samples); '
                  f"health rss {hf.get('memory', {}).get('rss_kib')} KiB, peak {hf.get('memory', {}).get('peak_rss_kib')} KiB")
        # pacing report (bursts through the pty)
        log = sc.write_log
        burst_rates = []
        for k in range(int(write_s // args.period_s)):
            t0, t1 = k * args.period_s, k * args.period_s + args.burst_s
            b0 = next((b for (t, b) in log if t >= t0), None)
            b1 = next((b for (t, b) in log if t >= t1), None)
            if b0 is not None and b1 is not None:
                burst_rates.append((b1 - b0) / FRAME_BYTES * ROWS_PER_FRAME / args.burst_s)
        target = args.rate * args.burst_factor
        lag = max((pacer.frames_by(t) * FRAME_BYTES - b) / FRAME_BYTES * ROWS_PER_FRAME / args.rate for (t, b) in log)
        if burst_rates:
            print(f'        pacing: {write_s:.1f} s of writing, burst rate achieved min {min(burst_rates):.0f} / median '
                  f'{sorted(burst_rates)[len(burst_rates) // 2]:.0f} samples/s (target {target}), max lag behind the '
                  f'schedule {lag:.2f} s of nominal rate')
            if min(burst_rates) < 0.5 * target:
                print('        WARN: the pty path (socat + service) did not keep up with the burst rate; the writer '
                      'was held back (no data is lost, the counters are still exact)')
        for name, h in sc.events:
            print(f"        SIGUSR1 at {name}: frames {h['input']['frames']}, samples {h['input']['samples']}, "
                  f"lines {h['output']['lines']}")
    except Failure as e:
        checks.append(('run', False, str(e)))
        print(f'FAIL: {e}', flush=True)
    finally:
        sc.stop_sampler = True
        if sc.proc is not None and sc.proc.poll() is None:
            sc.proc.kill()
            sc.proc.wait()
        sc.close_writer()
        if sc.socat is not None and sc.socat.poll() is None:
            sc.stop_socat()
    failed = [c for c in checks if not c[1]]
    if failed:
        for f in ('stream.err', 'socat1.log', 'socat2.log', 'out.jsonl'):
            p = os.path.join(work, f)
            if os.path.exists(p) and os.path.getsize(p):
                with open(p, 'rb') as fh:
                    tail = fh.read()[-1500:].decode('utf-8', 'replace')
                print(f'--- tail of {f}:\n{tail}', file=sys.stderr)
    if args.keep or failed and args.keep_on_failure:
        print(f'(work directory kept: {work})')
    else:
        shutil.rmtree(work, ignore_errors=True)
    print()
    if failed:
        print(f'FAIL: stream_fault_test.py: {len(failed)} check(s) violated:')
        for name, _, detail in failed:
            print(f'  - {name}: {detail}')
        return 1
    print(f'PASS: stream_fault_test.py ({len(checks)} checks)')
    return 0


def main():
    if len(sys.argv) > 1 and sys.argv[1] == '--as-mock-service':
        return mock_service(sys.argv[2:])
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('underfoot')
    p.add_argument('--samples', type=int, default=1_000_000)
    p.add_argument('--rate', type=int, default=50_000, help='nominal samples/s')
    p.add_argument('--burst-factor', type=float, default=10.0)
    p.add_argument('--period-s', type=float, default=2.0)
    p.add_argument('--burst-s', type=float, default=0.2)
    p.add_argument('--garbage', type=float, default=0.01, help='fraction of the bytes replaced')
    p.add_argument('--noise', choices=('episodes', 'uniform'), default='uniform')
    p.add_argument('--rows-per-frame', type=int, default=2, help='rows (samples) per binary frame')
    p.add_argument('--seed', type=int, default=20240611)
    p.add_argument('--protect', type=int, default=100, help='undamaged frames at the start, middle and end')
    p.add_argument('--stall-s', type=float, default=30.0)
    p.add_argument('--check-harness', action='store_true', help='run against the built-in Python model of the service')
    p.add_argument('--keep', action='store_true', help='keep the work directory')
    p.add_argument('--keep-on-failure', action='store_true')
    args = p.parse_args()
    set_rows_per_frame(args.rows_per_frame)
    return run(args)


if __name__ == '__main__':
    sys.exit(main())
