#!/usr/bin/python3
"""`underfoot stream --framing binary` with a recipe model (docs/stream.md, "Binary frames for a
recipe model"): the foot-force preset (recipes/foot_force_strides.toml) trained on the simulated
walks, one walk sent as checksummed int16 frames.

1. Clean: the frames give exactly the windows of the same samples sent as text lines
   `time,left,right` with time = row / 20 Hz (labels and probabilities as parsed doubles).
2. Damaged: garbage between frames, a frame with a bad checksum (a gap of its rows), a repeated
   frame, a late frame, a frame with the wrong channel count, and a sender that restarts its
   sequence numbers. The health counters must equal what was sent, exactly; every window before the
   first damage must equal the clean run's; the restart must show as one clock_reset line.

Usage: /usr/bin/python3 tests/cli/recipe_binary_stream_test.py <path-to-underfoot>
"""
import csv
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib

if len(sys.argv) != 2:
    print(__doc__, file=sys.stderr)
    sys.exit(2)
U = os.path.realpath(sys.argv[1])
W = tempfile.mkdtemp(prefix='underfoot_recipe_binary_')
RATE = 20.0
ROWS = 2  # rows per frame
FAILED = []


def fail(msg):
    print(f'FAIL: {msg}\n(work directory kept: {W})', file=sys.stderr)
    sys.exit(1)


def check(what, ok, detail=''):
    print(f"   {'ok  ' if ok else 'FAIL'} {what}{': ' + detail if detail else ''}", flush=True)
    if not ok:
        FAILED.append(what)


def run(cmd, stdin=b''):
    p = subprocess.run(cmd, input=stdin, capture_output=True, timeout=300, cwd=W)
    return p.returncode, p.stdout.decode(), p.stderr.decode()


def frame(seq, rows, channels=2):
    """One frame (src/core/include/underfoot/core/sample_frames.hpp): sync, type, C, L, seq, rows, CRC."""
    payload = b''.join(struct.pack('<' + 'h' * channels, *r) for r in rows)
    body = bytes([0x01, channels, len(payload)]) + struct.pack('<I', seq & 0xFFFFFFFF) + payload
    return b'\xa5\x5a' + body + struct.pack('<I', zlib.crc32(body))


def stream(data, health):
    rc, out, err = run([U, 'stream', '-m', 'm.model', '--framing', 'binary', '-i', '-', '--health', health, '-q'],
                       data)
    if rc != 0:
        fail(f'stream --framing binary exited {rc}: {err}')
    records = [json.loads(line) for line in out.splitlines()]
    with open(os.path.join(W, health)) as f:
        return records, json.load(f)


def windows(records):
    return [{k: v for k, v in r.items() if k != 'latency_us'} for r in records if 'window' in r]


print('1. simulate the walks and train the foot-force preset', flush=True)
for cmd in ([U, '-q', 'simulate', 'foot_force', '--dataset', 'walks'],
            [U, '-q', 'train', '--recipe', 'foot_force_strides', '--data', 'walks', '-o', 'm.model']):
    rc, _, err = run(cmd)
    if rc != 0:
        fail(f'{" ".join(cmd[1:])} exited {rc}: {err}')
with open(os.path.join(W, 'walks', 'soft_rough_foam', 'walk_01.csv'), newline='') as f:
    rows = [(int(r['left']), int(r['right'])) for r in csv.DictReader(f)]
n = len(rows) // ROWS * ROWS
rows = rows[:n]
print(f'   {n} samples of soft_rough_foam/walk_01.csv', flush=True)

print('2. clean: binary frames against text lines of the same samples', flush=True)
text = ''.join(f'{repr(i / RATE)},{l},{r}\n' for i, (l, r) in enumerate(rows)).encode()
rc, out, err = run([U, 'stream', '-m', 'm.model', '-i', '-', '-q'], text)  # one stream: its own lines
if rc != 0:
    fail(f'text stream exited {rc}: {err}')
reference = windows([json.loads(line) for line in out.splitlines()])
frames = [frame(i, rows[i:i + ROWS]) for i in range(0, n, ROWS)]
records, health = stream(b''.join(frames), 'clean.json')
got = windows(records)
check('windows', len(reference) > 50 and got == reference, f'{len(got)} binary, {len(reference)} text')
inp = health['inputs'][0]
check('clean counters', (inp['framing'], inp['frames'], inp['frame_rows'], inp['samples'], inp['dropped_rows'],
                         inp['gaps'], inp['discarded_bytes']) == ('binary', len(frames), n, n, 0, 0, 0),
      json.dumps({k: inp[k] for k in ('frames', 'frame_rows', 'samples', 'dropped_rows', 'gaps')}))

print('3. damaged: garbage, a bad checksum, repeated, late, wrong channels, a restarted sender', flush=True)
F = len(frames)
bad_crc, repeated, late, wrong, restart = F // 4, F // 3, F // 2, F // 2 + 10, 3 * F // 4
garbage = b'\x00\xffnoise\xa5\x13'  # no sync pair inside: every byte discarded
data = bytearray(garbage)
discarded = len(garbage)
sent = dict(frames=0, rows=0, dropped=0, late=0)
for k in range(F):
    seq = k * ROWS if k < restart else (k - restart) * ROWS  # the sender restarts at 0
    f = frame(seq, rows[k * ROWS:(k + 1) * ROWS])
    if k == bad_crc:
        f = f[:-1] + bytes([f[-1] ^ 0x55])
        data += f  # a complete frame whose checksum fails: dropped, its rows a gap
        discarded += len(f)
        continue
    data += f
    sent['frames'] += 1
    sent['rows'] += ROWS
    if restart <= k < restart + 8:  # behind the expected number: 7 dropped, the eighth is followed
        sent['late'] += 1
        if k < restart + 7:
            sent['dropped'] += ROWS
    if k == repeated:
        data += f
        sent['frames'] += 1
        sent['rows'] += ROWS
        sent['dropped'] += ROWS
    if k == late:
        data += frame((k - 3) * ROWS, rows[(k - 3) * ROWS:(k - 2) * ROWS])
        sent['frames'] += 1
        sent['rows'] += ROWS
        sent['dropped'] += ROWS
        sent['late'] += 1
    if k == wrong:
        data += frame(k * ROWS, [(1, 2, 3)] * ROWS, channels=3)
        sent['frames'] += 1
        sent['rows'] += ROWS
        sent['dropped'] += ROWS
    if k == restart // 2:
        data += garbage
        discarded += len(garbage)
records, health = stream(bytes(data), 'damaged.json')
inp = health['inputs'][0]
want = dict(frames=sent['frames'], frame_rows=sent['rows'], samples=sent['rows'] - sent['dropped'],
            dropped_rows=sent['dropped'], gaps=1, missed_rows=ROWS, repeated=1, late=sent['late'], wrong_channels=1,
            bad_checksums=1, discarded_bytes=discarded, sequence_restarts=1)
have = {k: inp[k] for k in want}
check('damaged counters', have == want, json.dumps(have) + ('' if have == want else ' want ' + json.dumps(want)))
check('frame_rows == samples + dropped_rows', inp['frame_rows'] == inp['samples'] + inp['dropped_rows'])
check('bytes == frame_bytes + discarded_bytes + pending_bytes',
      inp['bytes'] == len(data) == inp['frame_bytes'] + inp['discarded_bytes'] + inp['pending_bytes'])
first_damage_s = bad_crc * ROWS / RATE
before = [w for w in windows(records) if w['time_s'] < first_damage_s]
clean_before = [w for w in reference if w['time_s'] < first_damage_s]
check('windows before the first damage', len(before) > 10 and before == clean_before, f'{len(before)} windows')
resets = [r for r in records if r.get('event') == 'clock_reset']
after = [w for w in windows(records) if resets and w['time_s'] > resets[0]['time_s']]
check('the restart: one clock_reset, then windows again', len(resets) == 1 and len(after) > 5,
      f'{len(resets)} clock_reset line(s), {len(after)} windows after it')
check('recognizer counted the reset', health['recognizer']['clock_resets'] == 1)

print('4. refused: a text line where frames are expected is garbage, not a crash', flush=True)
records, health = stream(text[:2000], 'text_as_binary.json')
inp = health['inputs'][0]
check('text bytes as frames', inp['frames'] == 0 and inp['samples'] == 0 and inp['discarded_bytes'] +
      inp['pending_bytes'] == 2000 and not windows(records), json.dumps({k: inp[k] for k in ('frames',
                                                                                                'discarded_bytes')}))

if FAILED:
    fail(f'{len(FAILED)} check(s) failed: {", ".join(FAILED)}')
shutil.rmtree(W)
print('recipe binary stream: all checks passed')
