#!/usr/bin/python3
"""One check per row of the bad-input policy table of docs/stream.md, through `underfoot stream`.

A foot_force model is trained on a simulated walk; the test walk on one surface is then streamed
clean and with one kind of bad input at a time (text lines, sequenced text lines, binary frames,
UDP datagrams), and each run's health counters (--health), stderr messages and recognitions are
compared with what the policy says: the bad input is counted in the named counter, reported with
its place, and handled as documented (skipped, bridged, the stride restarted, resynchronised).

Usage: /usr/bin/python3 tests/cli/stream_policy_test.py <path-to-underfoot>
"""
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
import zlib

U = os.path.realpath(sys.argv[1])
W = tempfile.mkdtemp(prefix='underfoot_policy_')
CHECKS = []


def fail(msg):
    print(f'FAIL: {msg}', file=sys.stderr)
    sys.exit(1)


def check(row, ok, detail=''):
    CHECKS.append(row)
    print(f"   {'ok  ' if ok else 'FAIL'} {row}: {detail}")
    if not ok:
        fail(row)


def run(cmd, stdin_bytes=None, timeout=120):
    p = subprocess.run(cmd, input=stdin_bytes, capture_output=True, timeout=timeout, cwd=W)
    return p.returncode, p.stdout.decode('utf-8', 'replace'), p.stderr.decode('utf-8', 'replace')


def stream(name, data, framing='text', extra=()):
    """Streams `data` (bytes) from a file; returns (recognitions, health, stderr)."""
    path = os.path.join(W, name)
    with open(path, 'wb') as f:
        f.write(data)
    health = path + '.health.json'
    rc, out, err = run([U, 'stream', '-m', 'm.model', '-i', path, '--framing', framing, '--health', health, *extra])
    if rc != 0:
        fail(f'{name}: stream exited {rc}: {err[-2000:]}')
    recs = [json.loads(line) for line in out.splitlines()]
    with open(health) as f:
        return recs, json.load(f), err


def labels(recs):
    return [(r['label'], r['stride_samples'], tuple(r['probabilities'].values())) for r in recs]


def frame(seq, rows, channels=2, kind=1):
    payload = b''.join(struct.pack('<' + 'h' * channels, *r) for r in rows)
    body = bytes([kind, channels, len(payload)]) + struct.pack('<I', seq) + payload
    return b'\xa5\x5a' + body + struct.pack('<I', zlib.crc32(body))


def frames(samples, rows=2, start=0):
    out = []
    for i in range(0, len(samples) - len(samples) % rows, rows):
        out.append(frame(start + i, samples[i:i + rows]))
    return out


print('== train a model on a simulated walk')
rc, _, err = run([U, 'simulate', '-q', 'foot_force', '-o', 'walk.csv', '--test-strides', '40'])
rc2, _, err2 = run([U, 'train', '-q', '-i', 'walk.csv', '-o', 'm.model'])
if rc or rc2:
    fail(f'simulate/train failed: {err}{err2}')
walk = []
with open(os.path.join(W, 'walk.csv')) as f:
    next(f)
    for line in f:
        if line.startswith('#'):
            continue
        t, left, right, label, trial = line.strip().split(',')
        if label == 'hard_smooth_wood' and trial == '1':
            walk.append((int(left), int(right)))
walk = walk[:4000]  # ~50 strides
text = ''.join(f'{a},{b}\n' for a, b in walk).encode()
clean, h0, _ = stream('clean.txt', text)
check('clean text stream', len(clean) > 30 and h0['input']['samples'] == len(walk) and h0['input']['malformed'] == 0,
      f"{len(clean)} strides from {h0['input']['samples']} samples")


def with_line(k, bad):
    lines = text.decode().splitlines(keepends=True)
    return (''.join(lines[:k]) + bad + ''.join(lines[k:])).encode() if isinstance(bad, str) else \
        ''.join(lines[:k]).encode() + bad + ''.join(lines[k:]).encode()


print('== text protocol, no sequence numbers: a bad line is skipped and counted, the stride goes on')
for row, bad, counter, message in [
    ('NaN value', 'nan,5\n', 'malformed', "bad.txt:1001:1: left value 'nan' is not an integer; line skipped"),
    ('Inf value', '5,inf\n', 'malformed', "bad.txt:1001:3: right value 'inf' is not an integer; line skipped"),
    ('value out of the sensor range', '5,1024\n', 'out_of_range', "bad.txt:1001:3: right value '1024' is not an ADC count 0..1023"),
    ('negative value', '-3,5\n', 'out_of_range', "bad.txt:1001:1: left value '-3' is not an ADC count 0..1023"),
    ('wrong number of fields', '1,2,3,4\n', 'malformed', "bad.txt:1001:7: expected 'left,right' or 'seq,left,right'"),
    ('binary garbage in a line', b'\x00\xff\x13,7\n', 'malformed', "bad.txt:1001:1: left value '\\x00\\xff\\x13' is not an integer"),
]:
    recs, h, err = stream('bad.txt', with_line(1000, bad))
    check(f'text: {row}', h['input'][counter] == 1 and message in err and labels(recs) == labels(clean),
          f"{counter} = {h['input'][counter]}, stderr names the place, recognitions identical to the clean stream")

overlong = ('9' * 5000 + '\n')
recs, h, err = stream('overlong.txt', with_line(1000, overlong))
check('text: overlong line (> 4096 bytes)', h['input']['overlong_lines'] == 1 and h['input']['malformed'] == 0
      and h['input']['samples'] == len(walk) and labels(recs) == labels(clean),
      f"overlong_lines {h['input']['overlong_lines']}, discarded to its newline, the next line parsed")

print('== text protocol with sequence numbers (seq,left,right)')
seq_lines = [f'{i},{a},{b}\n' for i, (a, b) in enumerate(walk)]
seq_clean, hs, _ = stream('seq.txt', ''.join(seq_lines).encode())
check('sequenced text equals plain text', labels(seq_clean) == labels(clean) and hs['input']['sequenced_rows'] == len(walk), '')

gap = seq_lines[:1000] + seq_lines[1005:]
recs, h, err = stream('gap.txt', ''.join(gap).encode())
i = h['input']
check('sequence gap <= --max-fill: bridged', i['gaps'] == 1 and i['missed_samples'] == 5 and i['filled_samples'] == 5
      and h['recognizer']['resets'] == 0 and abs(len(recs) - len(clean)) <= 1 and 'seq 1005: 5 sample(s) missing' in err,
      f"gaps {i['gaps']}, missed {i['missed_samples']}, filled {i['filled_samples']}, resets {h['recognizer']['resets']}")
filled = [r for r in recs if r['filled_samples'] > 0]
check('a recognition spanning filled samples says so', len(filled) == 1 and filled[0]['filled_samples'] == 5,
      f"{[r['filled_samples'] for r in filled]}")

gap = seq_lines[:1000] + seq_lines[1100:]
recs, h, err = stream('longgap.txt', ''.join(gap).encode())
i = h['input']
check('sequence gap > --max-fill: the stride restarts', i['missed_samples'] == 100 and i['filled_samples'] == 0
      and h['recognizer']['resets'] == 1, f"missed {i['missed_samples']}, resets {h['recognizer']['resets']}")

dup = seq_lines[:1000] + [seq_lines[999]] + seq_lines[1000:]
recs, h, err = stream('dup.txt', ''.join(dup).encode())
check('repeated sequence number: dropped', h['input']['repeated'] == 1 and labels(recs) == labels(clean)
      and 'seq 999: repeated; dropped' in err, f"repeated {h['input']['repeated']}, recognitions identical")

swap = seq_lines[:1000] + [seq_lines[1001], seq_lines[1000]] + seq_lines[1002:]
recs, h, err = stream('swap.txt', ''.join(swap).encode())
i = h['input']
check('out-of-order sequence number: dropped (its slot bridged)', i['late'] == 1 and i['gaps'] == 1 and i['filled_samples'] == 1
      and 'seq 1000: older than the expected 1002 (out of order); dropped' in err,
      f"late {i['late']}, gaps {i['gaps']}, filled {i['filled_samples']}")

print('== binary frames')
fr = frames(walk)
bin_clean, hb, _ = stream('clean.bin', b''.join(fr), 'binary')
check('clean binary stream equals the text stream', labels(bin_clean) == labels(clean) and hb['input']['frames'] == len(fr), '')

garbage = b'\x00\x13\xa5\xa5\x5a\x01\x77' * 3
recs, h, _ = stream('garbage.bin', b''.join(fr[:500]) + garbage + b''.join(fr[500:]), 'binary')
i = h['input']
check('binary garbage between frames: skipped, resynchronised', i['discarded_bytes'] == len(garbage) and i['frames'] == len(fr)
      and labels(recs) == labels(clean), f"discarded {i['discarded_bytes']} bytes, all {i['frames']} frames decoded")

damaged = bytearray(fr[500])
damaged[12] ^= 0x10
recs, h, _ = stream('crc.bin', b''.join(fr[:500]) + bytes(damaged) + b''.join(fr[501:]), 'binary')
i = h['input']
check('damaged frame (checksum): dropped, its rows bridged', i['bad_checksums'] == 1 and i['missed_samples'] == 2
      and i['filled_samples'] == 2 and i['bytes'] == i['frame_bytes'] + i['discarded_bytes'] + i['pending_bytes'],
      f"bad_checksums {i['bad_checksums']}, missed {i['missed_samples']}, filled {i['filled_samples']}")

bad_header = b'\xa5\x5a\x07\x02\x04'
recs, h, _ = stream('header.bin', b''.join(fr[:500]) + bad_header + b''.join(fr[500:]), 'binary')
check('impossible frame header: skipped', h['input']['bad_headers'] == 1 and h['input']['frames'] == len(fr), '')

oor = fr[:500] + [frame(1000, [(5, 4000), walk[1001]])] + fr[501:]
recs, h, err = stream('oor.bin', b''.join(oor), 'binary')
i = h['input']
check('sample out of the sensor range in a valid frame: a missing sample, bridged', i['out_of_range'] == 1
      and i['filled_samples'] == 1 and 'left 5 right 4000 outside the ADC range 0..1023' in err,
      f"out_of_range {i['out_of_range']}, filled {i['filled_samples']}")

three = fr[:500] + [frame(1000, [(1, 2, 3), (4, 5, 6)], channels=3)] + fr[501:]
recs, h, _ = stream('channels.bin', b''.join(three), 'binary')
i = h['input']
check('frame with the wrong number of channels: dropped', i['wrong_channels'] == 1 and i['dropped_rows'] == 2
      and i['frame_rows'] == i['samples'] + i['out_of_range'] + i['dropped_rows'], f"wrong_channels {i['wrong_channels']}")

recs, h, _ = stream('cut.bin', b''.join(fr) + fr[0][:7], 'binary')
check('partial frame at the end of the input: pending, counted', h['input']['pending_bytes'] == 7
      and h['input']['bytes'] == h['input']['frame_bytes'] + h['input']['discarded_bytes'] + 7, '')

rc, _, err = run([U, 'stream', '-m', 'm.model', '-i', os.path.join(W, 'clean.txt'), '--framing', 'binary', '--max-fill', '2000'])
check('--max-fill out of range refused', rc != 0 and 'max-fill' in err, err.strip()[:120])

print('== UDP input, Unix socket output, signals')
port_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
port_sock.bind(('127.0.0.1', 0))
port = port_sock.getsockname()[1]
port_sock.close()
sock_path = os.path.join(W, 'out.sock')
health = os.path.join(W, 'udp.health.json')
svc = subprocess.Popen([U, 'stream', '-m', 'm.model', '-i', f'udp:{port}', '--framing', 'binary', '--health', health,
                        '--unix-socket', sock_path], stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=W)
for _ in range(100):
    if os.path.exists(sock_path):
        break
    time.sleep(0.05)
client = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
client.connect(sock_path)
time.sleep(0.3)  # the service accepts the client between reads
tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
for k in range(0, len(fr), 20):  # 20 frames per datagram
    tx.sendto(b''.join(fr[k:k + 20]), ('127.0.0.1', port))
    time.sleep(0.001)
time.sleep(0.5)
svc.send_signal(signal.SIGUSR1)
time.sleep(0.3)
svc.send_signal(signal.SIGTERM)
out, err = svc.communicate(timeout=30)
client.settimeout(5)
got = b''
while True:
    try:
        chunk = client.recv(1 << 16)
    except socket.timeout:
        break
    if not chunk:
        break
    got += chunk
with open(health) as f:
    hu = json.load(f)
stdout_recs = [json.loads(x) for x in out.decode().splitlines()]
socket_recs = [json.loads(x) for x in got.decode().splitlines()]
err = err.decode()
check('UDP datagrams: the same recognitions as the file', labels(stdout_recs) == labels(clean)
      and hu['input']['datagrams'] == (len(fr) + 19) // 20, f"{len(stdout_recs)} strides, {hu['input']['datagrams']} datagrams")
check('Unix socket client gets every line stdout gets', socket_recs == stdout_recs and hu['output']['clients_accepted'] == 1,
      f'{len(socket_recs)} lines')
check('SIGUSR1 prints health, SIGTERM exits 0 with the health file', svc.returncode == 0 and '"type":"health"' in err
      and hu['type'] == 'health' and not os.path.exists(sock_path), f'exit {svc.returncode}, socket removed')

print('== refusals at start-up')
for row, cmd, message in [
    ('missing input', ['-i', os.path.join(W, 'nope.txt')], 'nope.txt: cannot open the input'),
    ('bad UDP port', ['-i', 'udp:70000'], "'70000' is not a UDP port"),
    ('unsupported baud rate', ['-i', '/dev/null', '--baud', '12345'], '/dev/null: baud rate 12345 is not one termios supports'),
    ('a directory as input', ['-i', W], 'is a directory'),
]:
    rc, _, err = run([U, 'stream', '-m', 'm.model', *cmd])
    check(f'refused: {row}', rc != 0 and message in err, err.strip()[:160])

with open(os.path.join(W, 'm.model'), 'rb') as f:
    image = f.read()
with open(os.path.join(W, 'other.model'), 'wb') as f:
    f.write(image.replace(b' foot_force ', b' classifier ', 1))
rc, _, err = run([U, 'stream', '-m', 'other.model', '-i', os.path.join(W, 'clean.txt')])
check('refused: a model kind stream does not take', rc != 0 and "other.model: a 'classifier' model; stream takes foot_force, "
      "impact_pad, wheel_energy or recipe_model models" in err, err.strip()[:160])
with open(os.path.join(W, 'flipped.model'), 'wb') as f:
    f.write(image[:200] + bytes([image[200] ^ 0x04]) + image[201:])
rc, _, err = run([U, 'stream', '-m', 'flipped.model', '-i', os.path.join(W, 'clean.txt')])
check('refused: a bit-flipped model file', rc != 0 and 'flipped.model: checksum mismatch' in err, err.strip()[:160])

print(f'PASS: stream_policy_test.py ({len(CHECKS)} checks)')
subprocess.run(['rm', '-rf', W])
