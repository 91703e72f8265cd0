#!/usr/bin/python3
"""`underfoot stream` with a recipe model as a service under faults, through two socat pty pairs.

A quick model is trained on BorealTC (recipes/borealtc.toml). Recorded runs with both streams (one
or two of every class) are concatenated, each run shifted in time so that the times of each stream
increase strictly, into a wheel stream (6.5 Hz: time,curL,curR,velL,velR) and an IMU stream (100 Hz:
time,wx,wy,wz,ax,ay,az), each with its header line. Each goes into its own socat pseudo-terminal
pair, read by `underfoot stream -m M --input wheel=<pty> --input imu=<pty> --health H -q`:

  * at full speed, in bursts: the feeder writes one stream ahead of the other by 0.2 to 2 s of
    recording time, then the other past it, as fast as the ptys take the bytes;
  * damaged: 1 % of the bytes of each stream (seeded random positions) are replaced by a byte that
    differs from the original (the header, the first and the last lines, and the lines around the
    unplug carry no damage);
  * unplugged: in the middle the wheel pty is unplugged (its socat killed) after the first half of
    a line was sent and read, and replugged ~0.5 s later under the same name; the feeder goes on
    with the next line (the imu pty stays).

The expected input counters come from this script's own model of the documented line rules
(docs/stream.md: lines at '\\n', a '\\r' before it removed, at most 4096 bytes; a recipe line is
`time,v1..vn` or named by a header line; empty and '#' lines skipped; '!' lines control lines;
numbers as C++ from_chars),
run on the exact bytes sent, damage included. Checked exactly, per input: bytes, lines, the lines
cut by the unplug, overlong lines, samples, header lines, skipped lines and each bad-line counter
(every damaged line lands in exactly one of them, or is still a sample), pending bytes, connects
and disconnects; lines sent == samples + header + skipped + bad lines + control lines + cut (+ overlong). Per
stream: the parsed samples == accepted + dropped (not increasing, duplicate, non-finite, after the
end). The windows and notices on stdout match the health counters, windows come before and after
the unplug, thousands of them; SIGUSR1 health lines, SIGTERM exit 0 with the health file written.

Usage: /usr/bin/python3 tests/cli/recipe_stream_fault_test.py <path-to-underfoot> <repo-root> [options]
       (tests/cli/recipe_stream_fault_test.sh wraps it for ctest; exit 77 = skip)
"""
import argparse
import bisect
import csv
import json
import math
import os
import random
import re
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import termios
import time
import tty

MAX_LINE = 4096
STREAMS = ('wheel', 'imu')
HEADERS = {'wheel': ['time', 'curL', 'curR', 'velL', 'velR'], 'imu': ['time', 'wx', 'wy', 'wz', 'ax', 'ay', 'az']}
FILES = {'wheel': 'pro_{}.csv', 'imu': 'imu_{}.csv'}
# Two or three runs of every class, with both streams (about 620 s of recording), in this order.
RUNS = ['ICE/02', 'ASPHALT/00', 'SNOW/05', 'FLOORING/02', 'SANDY_LOAM/06', 'ICE/03', 'SNOW/07', 'ASPHALT/04',
        'FLOORING/08', 'SANDY_LOAM/01', 'SNOW/25', 'ICE/12', 'ASPHALT/06']


class Failure(Exception):
    pass


# ---- The documented line rules (docs/stream.md), written from the description ------------------------
DECIMAL = re.compile(rb'-?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?')
SPECIAL = re.compile(rb'-?(?:[iI][nN][fF](?:[iI][nN][iI][tT][yY])?|[nN][aA][nN](?:\([0-9A-Za-z_]*\))?)')


def number(field):
    """C++ std::from_chars (general format) over the whole field: ('ok', value), ('non_finite',) or
    ('bad',) (not a number, not all of it, or out of the range of a double)."""
    if SPECIAL.fullmatch(field):
        return ('non_finite',)
    if not DECIMAL.fullmatch(field):
        return ('bad',)
    v = float(field)
    mantissa = field.split(b'e')[0].split(b'E')[0]
    if math.isinf(v) or (v == 0.0 and any(c in b'123456789' for c in mantissa)):
        return ('bad',)   # overflow, or underflow to zero: result_out_of_range
    return ('ok', v)


class RefLineParser:
    """One stream's own input: `time,v1..vn` in the recipe's order, or by name after a header line
    (the first line whose time field is not a number)."""

    def __init__(self, header):
        self.names = header
        self.fields, self.time_field, self.channel_fields = len(header), 0, list(range(1, len(header)))
        self.first_seen = False

    def parse(self, line):
        if line.endswith(b'\r'):
            line = line[:-1]
        if not line or line[:1] == b'#':
            return ('skipped_lines',)
        if line[:1] == b'!':   # a control line (!learn ...; docs/open_set.md): a damaged one is refused by an event
            return ('command_lines',)
        f = line.split(b',')
        if not self.first_seen:
            self.first_seen = True
            if number(f[0])[0] == 'bad':   # "nan" is a number here: a data line, non-finite
                names = [x.decode('latin-1') for x in f]
                if any(c not in names for c in self.names):
                    return ('bad_header',)
                self.fields = len(f)
                self.time_field = names.index(self.names[0])
                self.channel_fields = [names.index(c) for c in self.names[1:]]
                return ('header_lines',)
        if len(f) != self.fields:
            return ('wrong_field_count',)
        values = []
        for k in [self.time_field] + self.channel_fields:
            r = number(f[k])
            if r[0] == 'bad':
                return ('not_a_number',)
            if r[0] == 'non_finite':
                return ('non_finite',)
            values.append(r[1])
        return ('samples', values[0])


class RefInput:
    """The line assembler (4096-byte lines, '\\r\\n', a partial line cut by a disconnect) and the
    parser of one input, fed the exact bytes the service gets."""

    KEYS = ('bytes', 'lines', 'overlong_lines', 'cut', 'samples', 'header_lines', 'skipped_lines', 'wrong_field_count',
            'not_a_number', 'non_finite', 'unknown_stream', 'bad_header', 'command_lines')

    def __init__(self, header):
        self.parser = RefLineParser(header)
        self.c = {k: 0 for k in self.KEYS}
        self.pending = b''
        self.overlong = False
        self.times = []          # parsed sample times, in order
        self.kinds = []          # per complete line: its counter, and whether it holds damage

    def push(self, data, damaged=()):
        """One segment of bytes (after a connect: nothing pending); `damaged` holds the positions of
        the damaged bytes, relative to the segment, sorted."""
        self.c['bytes'] += len(data)
        pieces = data.split(b'\n')
        pos = 0
        for k, piece in enumerate(pieces):
            start, pos = pos, pos + len(piece) + 1
            if k == 0:
                piece = self.pending + piece
            if k == len(pieces) - 1:   # no '\n' yet: pending
                if self.overlong or len(piece) > MAX_LINE:
                    if not self.overlong:
                        self.c['overlong_lines'] += 1
                    self.overlong, self.pending = True, b''
                else:
                    self.pending = piece
                break
            if self.overlong or len(piece) > MAX_LINE:
                if not self.overlong:
                    self.c['overlong_lines'] += 1
                self.overlong = False
                continue
            self.c['lines'] += 1
            if piece.endswith(b'\r'):
                piece = piece[:-1]
            r = self.parser.parse(piece)
            self.c[r[0]] += 1
            if r[0] == 'samples':
                self.times.append(r[1])
            i = bisect.bisect_left(damaged, start)
            self.kinds.append((r[0], i < len(damaged) and damaged[i] < pos))

    def reset(self):
        if self.pending or self.overlong:
            self.c['cut'] += 1
        self.pending, self.overlong = b'', False


def expected_verdicts(times, jump_s):
    """A stream's own time rule (docs/stream.md): accepted, duplicate, not increasing; a jump of
    more than jump_s restarts the stream (the next sample is accepted). Other streams' jumps also
    restart it, in an order the test does not know: this is printed, not checked."""
    c = dict(accepted=0, duplicate=0, not_increasing=0, resets=0)
    last = None
    for t in times:
        if last is not None and abs(t - last) > jump_s:
            c['resets'] += 1
            last = None
        if last is None or t > last:
            c['accepted'] += 1
            last = t
        elif t == last:
            c['duplicate'] += 1
        else:
            c['not_increasing'] += 1
    return c


# ---- The streams -----------------------------------------------------------------------------------------
def read_rows(path):
    with open(path, newline='') as f:
        r = csv.reader(f)
        header = next(r)
        return header, [row for row in r]


def build_lines(data_dir):
    """Per stream: the data lines (bytes, each ending in '\\n') and their times, runs concatenated."""
    out = {s: ([], []) for s in STREAMS}
    offset = 0.0
    for run in RUNS:
        folder, rid = run.split('/')
        end = offset
        for s in STREAMS:
            header, rows = read_rows(os.path.join(data_dir, folder, FILES[s].format(rid)))
            cols = [header.index(c) for c in HEADERS[s]]
            lines, times = out[s]
            tf = '{:.4f}' if s == 'wheel' else '{:.3f}'
            for row in rows:
                t = float(row[cols[0]]) + offset
                text = tf.format(t)
                if times and float(text) <= times[-1]:
                    raise Failure(f'{run} {s}: times do not increase after formatting ({text})')
                lines.append((','.join([text] + ['{:.6g}'.format(float(row[c])) for c in cols[1:]]) + '\n').encode())
                times.append(float(text))
            end = max(end, times[-1])
        offset = end + 0.5
    return out


def damage(lines, fraction, protect, rng):
    """The stream's bytes with `fraction` of them replaced (never inside protected lines); returns
    (bytes, line starts, sorted damaged positions)."""
    starts, pos = [], 0
    for b in lines:
        starts.append(pos)
        pos += len(b)
    data = bytearray(b''.join(lines))
    candidates = []
    for k, b in enumerate(lines):
        if k not in protect:
            candidates.extend(range(starts[k], starts[k] + len(b)))
    n = int(round(fraction * len(data)))
    positions = sorted(rng.sample(candidates, n))
    for p in positions:
        data[p] ^= rng.randrange(1, 256)
    starts.append(len(data))
    return bytes(data), starts, positions


# ---- Processes --------------------------------------------------------------------------------------------
class Pty:
    def __init__(self, work, name):
        self.work, self.name = work, name
        self.dev = os.path.join(work, f'{name}_sensor')   # the feeder's end
        self.host = os.path.join(work, f'{name}_host')    # the service's end
        self.proc, self.fd, self.runs = None, None, 0

    def start(self):
        self.runs += 1
        log = open(os.path.join(self.work, f'socat_{self.name}{self.runs}.log'), 'wb')
        self.proc = subprocess.Popen(['socat', '-d', '-d', f'pty,raw,echo=0,link={self.dev}', f'pty,raw,echo=0,link={self.host}'],
                                     stdout=log, stderr=log)
        log.close()
        deadline = time.monotonic() + 5
        while not (os.path.exists(self.dev) and os.path.exists(self.host)):
            if self.proc.poll() is not None:
                raise Failure(f'socat ({self.name}): exited early with status {self.proc.returncode}')
            if time.monotonic() > deadline:
                raise Failure(f'socat ({self.name}): did not create both pty links within 5 s')
            time.sleep(0.02)

    def stop(self):
        self.close()
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        deadline = time.monotonic() + 2
        while (os.path.lexists(self.dev) or os.path.lexists(self.host)) and time.monotonic() < deadline:
            time.sleep(0.02)

    def open(self):
        self.fd = os.open(self.dev, os.O_WRONLY | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(self.fd, termios.TCSANOW)

    def close(self):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


class Service:
    def __init__(self, cmd, work):
        self.out_path = os.path.join(work, 'out.jsonl')
        self.err_path = os.path.join(work, 'stream.err')
        with open(self.out_path, 'wb') as out, open(self.err_path, 'wb') as err:
            self.proc = subprocess.Popen(cmd, stdout=out, stderr=err, stdin=subprocess.DEVNULL)
        self.offset, self.rest, self.health, self.other, self.usr1 = 0, b'', [], [], 0

    def alive(self):
        if self.proc.poll() is not None:
            raise Failure(f'service: exited during the run with status {self.proc.returncode}')

    def refresh(self):
        with open(self.err_path, 'rb') as f:
            f.seek(self.offset)
            chunk = f.read()
        self.offset += len(chunk)
        lines = (self.rest + chunk).split(b'\n')
        self.rest = lines.pop()
        for line in lines:
            try:
                j = json.loads(line)
                (self.health if j.get('type') == 'health' else self.other).append(j)
            except ValueError:
                self.other.append(line.decode('utf-8', 'replace'))

    def health_now(self, why, timeout=10.0):
        self.alive()
        self.refresh()
        before = len(self.health)
        os.kill(self.proc.pid, signal.SIGUSR1)
        self.usr1 += 1
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            time.sleep(0.02)
            self.refresh()
            if len(self.health) > before:
                return self.health[-1]
            self.alive()
        raise Failure(f'SIGUSR1: no health line on stderr within {timeout:.0f} s ({why})')

    def wait_health(self, why, cond, timeout):
        deadline = time.monotonic() + timeout
        h = None
        while time.monotonic() < deadline:
            h = self.health_now(why)
            if cond(h):
                return h
            time.sleep(0.1)
        raise Failure(f'{why}: not reached within {timeout:.0f} s; last health: {json.dumps(h)[:3000]}')


def write_all(ptys, jobs, stall_s):
    """jobs: [(stream, bytes)], written in order, each in full, as fast as its pty takes them."""
    for s, data in jobs:
        fd = ptys[s].fd
        mv, pos, last = memoryview(data), 0, time.monotonic()
        while pos < len(data):
            try:
                n = os.write(fd, mv[pos:])
            except BlockingIOError:
                n = 0
            if n:
                pos += n
                last = time.monotonic()
            else:
                select.select([], [fd], [], 0.05)
                if time.monotonic() - last > stall_s:
                    raise Failure(f'feeder: {s}: no byte accepted for {stall_s:.0f} s (the service stopped reading?)')


def schedule(lines, starts, data, ranges, rng):
    """Bursts over the line ranges {stream: (a, b)}: the stream behind in recording time is sent
    until it leads the other by 0.2 to 2 s. Returns [(stream, bytes)]."""
    pos = {s: ranges[s][0] for s in STREAMS}
    jobs = []
    while any(pos[s] < ranges[s][1] for s in STREAMS):
        live = [s for s in STREAMS if pos[s] < ranges[s][1]]
        s = min(live, key=lambda x: lines[x][1][pos[x]])
        other = 'imu' if s == 'wheel' else 'wheel'
        k = pos[s] + 1
        if pos[other] < ranges[other][1]:
            target = lines[other][1][pos[other]] + rng.uniform(0.2, 2.0)
            while k < ranges[s][1] and lines[s][1][k] <= target:
                k += 1
        else:
            k = ranges[s][1]
        jobs.append((s, data[s][starts[s][pos[s]]:starts[s][k]]))
        pos[s] = k
    return jobs


# ---- The test -----------------------------------------------------------------------------------------------
def run(args):
    U = os.path.realpath(args.underfoot)
    data_dir = os.path.join(os.path.realpath(args.root), '..', 'shared', 'data', 'borealtc_husky')
    work = tempfile.mkdtemp(prefix='recipe_stream_fault.')
    checks = []

    def check(name, ok, detail):
        checks.append((name, bool(ok), detail))
        print(f"   {'ok  ' if ok else 'FAIL'} {name}: {detail}", flush=True)

    ptys = {s: Pty(work, s) for s in STREAMS}
    svc = None
    t_all = time.monotonic()
    try:
        print('== 1. train a quick recipe model, build the streams', flush=True)
        model = os.path.join(work, 'm.model')
        t = time.monotonic()
        r = subprocess.run([U, '-q', 'train', '--recipe', os.path.join(args.root, 'recipes', 'borealtc.toml'), '--data', data_dir,
                            '-o', model, '--quick'], capture_output=True, text=True)
        if r.returncode != 0:
            raise Failure(f'train --recipe exited {r.returncode}: {r.stderr.strip()[-800:]}')
        print(f'   trained in {time.monotonic() - t:.1f} s', flush=True)
        t = time.monotonic()
        rng = random.Random(args.seed)
        lines = build_lines(data_dir)
        header = {s: (','.join(HEADERS[s]) + '\n').encode() for s in STREAMS}
        for s in STREAMS:   # the header line is line 0
            lines[s] = ([header[s]] + lines[s][0], [-math.inf] + lines[s][1])
        n_lines = {s: len(lines[s][0]) for s in STREAMS}
        cut = n_lines['wheel'] // 2                     # the wheel line cut by the unplug
        t_cut = lines['wheel'][1][cut]
        imu_cut = next(k for k, x in enumerate(lines['imu'][1]) if x > t_cut)
        protect = {s: set(range(0, 21)) | set(range(n_lines[s] - 20, n_lines[s])) for s in STREAMS}
        protect['wheel'] |= set(range(cut - 20, cut + 21))
        data, starts, positions = {}, {}, {}
        for s in STREAMS:
            data[s], starts[s], positions[s] = damage(lines[s][0], args.garbage, protect[s], rng)
        half = len(lines['wheel'][0][cut]) // 2
        # What the service gets: the wheel up to half of line `cut`, a disconnect, then from line cut + 1.
        seg = {'wheel': [(0, starts['wheel'][cut] + half), (starts['wheel'][cut + 1], len(data['wheel']))],
               'imu': [(0, len(data['imu']))]}
        exp, mid = {}, {}
        for s in STREAMS:
            ref = RefInput(HEADERS[s])
            for k, (a, b) in enumerate(seg[s]):
                if k > 0:
                    ref.reset()          # the unplug: the partial line is cut
                    mid[s] = dict(ref.c)
                lo, hi = bisect.bisect_left(positions[s], a), bisect.bisect_left(positions[s], b)
                ref.push(data[s][a:b], [x - a for x in positions[s][lo:hi]])
            exp[s] = ref
        sent_lines = {s: sum(data[s][a:b].count(b'\n') for a, b in seg[s]) for s in STREAMS}
        print(f"   {len(RUNS)} runs concatenated: {exp['wheel'].times[-1]:.0f} s of recording; wheel {n_lines['wheel']} lines "
              f"({len(data['wheel'])} bytes), imu {n_lines['imu']} lines ({len(data['imu'])} bytes)")
        for s in STREAMS:
            kinds = {}
            for kind, dam in exp[s].kinds:
                if dam:
                    kinds[kind] = kinds.get(kind, 0) + 1
            print(f"   {s}: {len(positions[s])} bytes damaged ({100 * len(positions[s]) / len(data[s]):.2f} %); the damaged lines "
                  f"land in: {kinds}")
        print(f'   ({time.monotonic() - t:.1f} s to build and model the streams)', flush=True)

        print('\n== 2. two socat pty pairs, start the service', flush=True)
        for p in ptys.values():
            p.start()
        health_path = os.path.join(work, 'health.json')
        cmd = [U, 'stream', '-m', model, '--input', f"wheel={ptys['wheel'].host}", '--input', f"imu={ptys['imu'].host}",
               '--health', health_path, '--reconnect-ms', '50', '-q']
        print('   ' + ' '.join(cmd))
        svc = Service(cmd, work)
        hosts = {os.path.realpath(p.host) for p in ptys.values()}
        deadline = time.monotonic() + 20
        while True:
            svc.alive()
            try:
                fds = {os.readlink(f'/proc/{svc.proc.pid}/fd/{fd}') for fd in os.listdir(f'/proc/{svc.proc.pid}/fd')}
            except OSError:
                fds = set()
            if hosts <= fds:
                break
            if time.monotonic() > deadline:
                raise Failure('service: did not open both ptys within 20 s')
            time.sleep(0.05)
        time.sleep(0.3)
        h = svc.health_now('after start')
        check('start: each input connected once', [i['connects'] for i in h['inputs']] == [1, 1],
              f"connects {[i['connects'] for i in h['inputs']]}")

        print(f'\n== 3. write wheel lines 0..{cut - 1} and imu lines 0..{imu_cut - 1} in bursts, then half of wheel '
              f'line {cut}', flush=True)
        for p in ptys.values():
            p.open()
        t_feed = time.monotonic()
        jobs = schedule(lines, starts, data, {'wheel': (0, cut), 'imu': (0, imu_cut)}, rng)
        jobs.append(('wheel', data['wheel'][starts['wheel'][cut]:starts['wheel'][cut] + half]))
        write_all(ptys, jobs, args.stall_s)
        sent_mid = {'wheel': starts['wheel'][cut] + half, 'imu': starts['imu'][imu_cut]}
        print(f'   {len(jobs)} bursts in {time.monotonic() - t_feed:.1f} s', flush=True)

        print('\n== 4. drain, unplug the wheel pty (kill its socat), replug it, go on', flush=True)
        h = svc.wait_health('drain before the unplug', lambda h: [i['bytes'] for i in h['inputs']] ==
                            [sent_mid['wheel'], sent_mid['imu']], 60)
        windows_before = h['recognizer']['windows']
        wi = h['inputs'][0]
        check('mid-run: the wheel input read every byte sent, the half line pending',
              wi['bytes'] == sent_mid['wheel'] and wi['pending_bytes'] == half and wi['cut'] == 0,
              f"bytes {wi['bytes']} (sent {sent_mid['wheel']}), pending {wi['pending_bytes']} (sent {half})")
        ptys['wheel'].stop()
        t_unplug = time.monotonic()
        h = svc.wait_health('the service notices the unplug', lambda h: h['inputs'][0]['disconnects'] >= 1, 15)
        print(f"   unplugged; the service saw it after {time.monotonic() - t_unplug:.2f} s (disconnects "
              f"{h['inputs'][0]['disconnects']}, cut {h['inputs'][0]['cut']})", flush=True)
        wi = h['inputs'][0]
        m = mid['wheel']
        same = {k: (wi[k], m[k]) for k in RefInput.KEYS if wi[k] != m[k]}
        check('at the unplug: the wheel input\'s counters are the model\'s (the half line cut)', not same,
              f"cut {wi['cut']}, lines {wi['lines']}, samples {wi['samples']}" + (f'; differences {same}' if same else ''))
        time.sleep(0.5)
        ptys['wheel'].start()
        h = svc.wait_health('the service reopens the wheel pty', lambda h: h['inputs'][0]['connects'] >= 2, 15)
        print(f"   replugged ({os.path.realpath(ptys['wheel'].host)}); connects {h['inputs'][0]['connects']}", flush=True)
        ptys['wheel'].open()

        print(f'\n== 5. write wheel lines {cut + 1}..{n_lines["wheel"] - 1} and imu lines {imu_cut}..{n_lines["imu"] - 1}',
              flush=True)
        t = time.monotonic()
        jobs = schedule(lines, starts, data, {'wheel': (cut + 1, n_lines['wheel']), 'imu': (imu_cut, n_lines['imu'])}, rng)
        write_all(ptys, jobs, args.stall_s)
        feed_s = time.monotonic() - t_feed
        print(f'   {len(jobs)} bursts in {time.monotonic() - t:.1f} s', flush=True)
        total = {s: sum(b - a for a, b in seg[s]) for s in STREAMS}
        last = svc.wait_health('drain at the end', lambda h: [i['bytes'] for i in h['inputs']] == [total['wheel'], total['imu']], 60)
        time.sleep(0.2)
        last = svc.health_now('drained')
        svc.proc.send_signal(signal.SIGTERM)
        try:
            rc = svc.proc.wait(30)
        except subprocess.TimeoutExpired:
            raise Failure('SIGTERM: the service did not exit within 30 s')
        svc.refresh()

        print('\n== 6. checks', flush=True)
        check('exit status 0 after SIGTERM', rc == 0, f'status {rc}')
        try:
            with open(health_path) as f:
                hf = json.load(f)
        except (OSError, ValueError) as e:
            raise Failure(f'health file: {e}')
        check('health file written, stop = SIGTERM', hf.get('type') == 'health' and hf.get('stop') == 'SIGTERM', f"stop {hf.get('stop')!r}")
        for k, s in enumerate(STREAMS):
            i = hf['inputs'][k]
            e = dict(exp[s].c, pending_bytes=len(exp[s].pending), connects=2 if s == 'wheel' else 1,
                     disconnects=1 if s == 'wheel' else 0)
            e['bad_lines'] = sum(e[x] for x in ('wrong_field_count', 'not_a_number', 'non_finite', 'unknown_stream', 'bad_header'))
            got = {x: i.get(x) for x in e}
            diff = {x: (got[x], e[x]) for x in e if got[x] != e[x]}
            check(f'{s} input: every counter as the model of the bytes sent', not diff and i['stream'] == s,
                  ', '.join(f'{x} {got[x]}' for x in ('bytes', 'lines', 'samples', 'header_lines', 'skipped_lines', 'bad_lines',
                                                      'wrong_field_count', 'not_a_number', 'non_finite', 'cut', 'overlong_lines')) +
                  (f'; DIFFERENT (service, model): {diff}' if diff else ''))
            check(f'{s} input: lines sent == samples + header + skipped + bad lines + command lines + cut (+ overlong)',
                  sent_lines[s] + (1 if s == 'wheel' else 0) ==
                  i['samples'] + i['header_lines'] + i['skipped_lines'] + i['bad_lines'] + i['command_lines'] + i['cut'] +
                  i['overlong_lines'],
                  f"{sent_lines[s]} complete lines sent{' + 1 cut' if s == 'wheel' else ''}: {i['samples']} + {i['header_lines']} + "
                  f"{i['skipped_lines']} + {i['bad_lines']} + {i['command_lines']} + {i['cut']} + {i['overlong_lines']}")
            st = hf['recognizer']['streams'][k]
            dropped = st['not_increasing'] + st['duplicate'] + st['non_finite'] + st['after_end']
            check(f'{s} stream: parsed samples == accepted + dropped (not increasing, duplicate, non-finite, after end)',
                  i['samples'] == st['samples'] + dropped and st['non_finite'] == 0 and st['after_end'] == 0,
                  f"{i['samples']} == {st['samples']} + {st['not_increasing']} + {st['duplicate']} + {st['non_finite']} + "
                  f"{st['after_end']}; overflow_dropped {st['overflow_dropped']}, silences {st['silences']}")
            v = expected_verdicts(exp[s].times, hf['recognizer']['clock_jump_s'])
            print(f"        {s}: the stream's own time rule alone predicts {v} (other streams' clock resets change it)")
        recs, notices, bad = [], [], 0
        with open(svc.out_path) as f:
            for line in f:
                try:
                    j = json.loads(line)
                except ValueError:
                    bad += 1
                    continue
                (notices if 'event' in j else recs).append(j)
        rz = hf['recognizer']
        check('stdout: every line JSON; windows == recognizer.windows == sum of view_windows; output.lines == stdout lines',
              bad == 0 and len(recs) == rz['windows'] == sum(rz['view_windows'].values()) and
              hf['output']['lines'] == len(recs) + len(notices),
              f"{len(recs)} windows ({rz['view_windows']}), {len(notices)} notices, {bad} bad lines")
        by = {}
        for x in notices:
            by[x['event']] = by.get(x['event'], 0) + 1
        check('notices match the counters: clock_reset == clock_resets, stream_silent == silences, stream_back <= silences',
              by.get('clock_reset', 0) == rz['clock_resets'] and
              by.get('stream_silent', 0) == sum(st['silences'] for st in rz['streams']) and
              by.get('stream_back', 0) <= by.get('stream_silent', 0), f'{by}')
        after = rz['windows'] - windows_before
        check('thousands of windows, before and after the unplug', rz['windows'] >= 2000 and windows_before > 0 and after > 0,
              f"{rz['windows']} windows: {windows_before} before, {after} after; skipped_invalid {rz['skipped_invalid']}, "
              f"clock_resets {rz['clock_resets']}")
        labels = {}
        for x in recs:
            labels[x['smoothed_label']] = labels.get(x['smoothed_label'], 0) + 1
        print(f'        smoothed labels {labels}')
        same = {k: (last['inputs'][n].get(k), hf['inputs'][n][k]) for n in range(2) for k in hf['inputs'][n]
                if k != 'connected' and last['inputs'][n].get(k) != hf['inputs'][n][k]}
        check('health file == the last SIGUSR1 health (drained, input counters)', not same, f'differences {same}' if same else 'equal')
        check('SIGUSR1: one health line on stderr per signal', len(svc.health) == svc.usr1,
              f'{svc.usr1} signals, {len(svc.health)} health lines' + (f'; other stderr: {svc.other[:3]}' if svc.other else ''))
        print(f"        feeding took {feed_s:.1f} s ({(total['wheel'] + total['imu']) / feed_s / 1e6:.2f} MB/s through the ptys); "
              f"peak RSS {hf['memory']['peak_rss_kib']} KiB; the whole test {time.monotonic() - t_all:.1f} s")
    except Failure as e:
        checks.append(('run', False, str(e)))
        print(f'FAIL: {e}', flush=True)
    finally:
        if svc is not None and svc.proc.poll() is None:
            svc.proc.kill()
            svc.proc.wait()
        for p in ptys.values():
            p.stop()
    failed = [c for c in checks if not c[1]]
    if failed:
        for f in ('stream.err', 'socat_wheel1.log', 'socat_wheel2.log', 'socat_imu1.log'):
            p = os.path.join(work, f)
            if os.path.exists(p) and os.path.getsize(p):
                with open(p, 'rb') as fh:
                    print(f"--- tail of {f}:\n{fh.read()[-1500:].decode('utf-8', 'replace')}", file=sys.stderr)
    if args.keep or failed:
        print(f'(work directory kept: {work})')
    else:
        shutil.rmtree(work, ignore_errors=True)
    print()
    if failed:
        print(f'FAIL: recipe_stream_fault_test.py: {len(failed)} check(s) violated:')
        for name, _, detail in failed:
            print(f'  - {name}: {detail}')
        return 1
    print(f'PASS: recipe_stream_fault_test.py ({len(checks)} checks)')
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('underfoot')
    p.add_argument('root', help='the repository (../shared/data beside it)')
    p.add_argument('--garbage', type=float, default=0.01, help='fraction of the bytes replaced')
    p.add_argument('--seed', type=int, default=20240611)
    p.add_argument('--stall-s', type=float, default=30.0)
    p.add_argument('--keep', action='store_true', help='keep the work directory')
    return run(p.parse_args())


if __name__ == '__main__':
    sys.exit(main())
