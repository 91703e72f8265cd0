#!/usr/bin/python3
"""The stream service against hostile peers and failing outputs (docs/stream.md, "Bad-input policy",
the rows tested by `hostile`): what a remote peer sends never stops it, it never takes what another
process owns, and every failed write ends it with a message, a non-zero exit and a health report
that says what was and was not delivered.

- a zero-length UDP datagram (the example of issue 20: it used to end the service with rc 0) is
  counted and ignored; the service keeps running and still recognises the samples that follow;
- an oversize datagram (over 16384 bytes) is counted and dropped whole, never read cut;
- a second `stream --unix-socket S` is refused while the first serves S, and the first's clients
  stay connected; a stale socket is replaced; a first instance whose S was replaced by another's
  leaves that one in place at exit; clients beyond the limit are refused and counted;
- SIGHUP stops the service like SIGTERM (rc 0, health written);
- `stream > /dev/full`: a message, a non-zero exit, health says 0 lines written;
- a reader that goes away (EPIPE, `| head`): stops, rc 0, as documented;
- a health file that cannot be written at exit (a file-size limit): a message, a non-zero exit,
  the previous health file untouched; a health folder that does not exist: refused at start-up.

Usage: /usr/bin/python3 tests/cli/stream_hostile_test.py <path-to-underfoot>
"""
import json
import os
import resource
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time

U = os.path.realpath(sys.argv[1])
W = tempfile.mkdtemp(prefix='underfoot_hostile_')
CHECKS = []
PROCS = []
NL = b'\n'


def fail(msg):
    print(f'FAIL: {msg}', file=sys.stderr)
    for p in PROCS:
        if p.poll() is None:
            p.kill()
    sys.exit(1)


def check(row, ok, detail=''):
    CHECKS.append(row)
    print(f"   {'ok  ' if ok else 'FAIL'} {row}: {detail}")
    if not ok:
        fail(row)


def run(cmd, timeout=120, **kw):
    p = subprocess.run(cmd, capture_output=True, timeout=timeout, cwd=W, **kw)
    return p.returncode, p.stdout.decode('utf-8', 'replace'), p.stderr.decode('utf-8', 'replace')


def start(args, **kw):
    kw.setdefault('stdout', subprocess.PIPE)
    kw.setdefault('stderr', subprocess.PIPE)
    p = subprocess.Popen([U, 'stream', '-m', 'm.model', *args], cwd=W, **kw)
    PROCS.append(p)
    return p


def free_udp_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(('127.0.0.1', 0))
    port = s.getsockname()[1]
    s.close()
    return port


def wait_for(pred, what, timeout=10.0):
    t = time.monotonic() + timeout
    while time.monotonic() < t:
        if pred():
            return
        time.sleep(0.02)
    fail(f'timed out waiting for {what}')


def wait_for_udp(proc, port):
    """Waits until the service has bound its UDP port (a bind of the same port then fails)."""
    def bound():
        if proc.poll() is not None:
            fail(f'the service exited early ({proc.returncode}): {proc.stderr.read().decode()[-1000:]}')
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.bind(('127.0.0.1', port))
            return False
        except OSError:
            return True
        finally:
            s.close()
    wait_for(bound, f'udp:{port} to be bound')


def wait_for_socket(proc, path):
    """Waits until the service accepts connections on its Unix socket (a stale file may be there before)."""
    def live():
        if proc.poll() is not None:
            fail(f'the service exited early ({proc.returncode}): {proc.stderr.read().decode()[-1000:]}')
        c = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            c.connect(path)
            return True
        except OSError:
            return False
        finally:
            c.close()
    wait_for(live, f'{path} to accept connections')


def finish(proc, sig=signal.SIGTERM, timeout=30):
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out.decode('utf-8', 'replace'), err.decode('utf-8', 'replace')


def load(path):
    with open(path) as f:
        return json.load(f)


def labels(lines):
    recs = [json.loads(x) for x in lines.splitlines() if x.strip()]
    return [(r['label'], r['stride_samples'], tuple(r['probabilities'].values())) for r in recs]


def read_lines(fd, n, timeout=30.0):
    """Reads from a pipe or socket file descriptor until n lines have come (the service has handled
    everything sent) and returns the bytes; fails after `timeout` s."""
    got = b''
    end = time.monotonic() + timeout
    while got.count(NL) < n:
        left = end - time.monotonic()
        if left <= 0:
            fail(f"only {got.count(NL)} of {n} lines within {timeout:.0f} s")
        r, _, _ = select.select([fd], [], [], left)
        if r:
            chunk = os.read(fd, 1 << 16)
            if not chunk:
                fail(f"end of output after {got.count(NL)} of {n} lines")
            got += chunk
    return got


def recv_all(sock, quiet_s=1.0):
    sock.settimeout(quiet_s)
    got = b''
    while True:
        try:
            chunk = sock.recv(1 << 16)
        except socket.timeout:
            break
        if not chunk:
            break
        got += chunk
    return got.decode('utf-8', 'replace')


print('== a foot_force model on a simulated walk (as stream_policy_test.py)')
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
with open(os.path.join(W, 'clean.txt'), 'wb') as f:
    f.write(text)
rc, out, err = run([U, 'stream', '-m', 'm.model', '-i', 'clean.txt'])
clean = labels(out)
if rc != 0 or len(clean) < 10:
    fail(f'clean stream: rc {rc}, {len(clean)} strides: {err[-1000:]}')
print(f'   clean file stream: {len(clean)} strides')

print('== UDP: empty and oversize datagrams')
port = free_udp_port()
health = os.path.join(W, 'udp.health.json')
svc = start(['-i', f'udp:{port}', '--health', health])
wait_for_udp(svc, port)
tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
tx.sendto(b'', ('127.0.0.1', port))  # the example of the issue: this used to end the service, rc 0
time.sleep(0.5)
check('zero-length datagram: the service keeps running', svc.poll() is None, f'poll() = {svc.poll()}')
MAX = 16384
chunks = [text[k:k + MAX] for k in range(0, len(text), MAX)]  # datagrams of exactly the limit; lines span them
check('the walk makes at least 2 datagrams of exactly the limit', len(chunks) >= 2 and len(chunks[0]) == MAX, f'{len(chunks)}')
oversize = b'1,2\n' * (MAX // 4 + 1)  # 16388 bytes of valid-looking samples: if any were read, the strides would change
for k, c in enumerate(chunks):
    tx.sendto(c, ('127.0.0.1', port))
    if k == 0:
        tx.sendto(b'', ('127.0.0.1', port))
        tx.sendto(oversize, ('127.0.0.1', port))
    time.sleep(0.02)
early = read_lines(svc.stdout.fileno(), len(clean)).decode()
check('after empty and oversize datagrams: still running', svc.poll() is None, '')
rc, out, err = finish(svc)
out = early + out
h = load(health)
i = h['input']
check('zero-length datagrams counted (empty_datagrams), not read as the end', i['empty_datagrams'] == 2 and rc == 0
      and h['stop'] == 'SIGTERM', f"empty_datagrams {i['empty_datagrams']}, rc {rc}, stop {h['stop']!r}")
check('oversize datagram counted and dropped whole (oversize_datagrams, oversize_bytes)',
      i['oversize_datagrams'] == 1 and i['oversize_bytes'] == len(oversize) and i['bytes'] == len(text)
      and i['datagrams'] == len(chunks) and i['max_datagram_bytes'] == MAX,
      f"oversize {i['oversize_datagrams']} ({i['oversize_bytes']} bytes), bytes {i['bytes']} of {len(text)}, "
      f"datagrams {i['datagrams']}")
check('samples after the empty and oversize datagrams still recognised, as from the file', labels(out) == clean
      and i['samples'] == len(walk), f'{len(labels(out))} strides, {i["samples"]} samples')
check('stderr reports the ignored datagrams', '2 empty and 1 oversize datagram(s) (over 16384 bytes) ignored' in err, err.strip()[-200:])

print('== Unix socket: a live socket is not taken over')
port = free_udp_port()
sock_path = os.path.join(W, 'live.sock')
health_a = os.path.join(W, 'a.health.json')
a = start(['-i', f'udp:{port}', '--unix-socket', sock_path, '--no-stdout', '--health', health_a])
wait_for_socket(a, sock_path)
c1 = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
c1.connect(sock_path)
time.sleep(0.3)
rc, out, err = run([U, 'stream', '-m', 'm.model', '-i', 'clean.txt', '--unix-socket', sock_path, '--health',
                    os.path.join(W, 'b.health.json')], timeout=30)
check('second stream --unix-socket S refused while the first serves S', rc != 0 and f'{sock_path}: the Unix socket is in use' in err
      and out == '' and not os.path.exists(os.path.join(W, 'b.health.json')), err.strip()[-300:])
check('the first instance still runs, its socket file still there', a.poll() is None and os.path.exists(sock_path), '')
c2 = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
c2.connect(sock_path)  # ENOENT or ECONNREFUSED here if the second had taken the path
time.sleep(0.3)
wait_for_udp(a, port)
for k in range(0, len(text), 8000):
    tx.sendto(text[k:k + 8000], ('127.0.0.1', port))
    time.sleep(0.02)
early1 = read_lines(c1.fileno(), len(clean)).decode()
rc, _, err = finish(a)
got1, got2 = early1 + recv_all(c1), recv_all(c2)
ha = load(health_a)
check("the first's clients stay connected and get every line", labels(got1) == clean and labels(got2) == clean and rc == 0,
      f'{len(labels(got1))} and {len(labels(got2))} strides of {len(clean)}, rc {rc}')
check('the first removes its own socket at exit', not os.path.exists(sock_path), '')

print('== Unix socket: stale socket replaced, a replaced socket left alone, the client limit')
stale = os.path.join(W, 'stale.sock')
k = start(['-i', f'udp:{free_udp_port()}', '--unix-socket', stale, '--no-stdout'])
wait_for_socket(k, stale)
k.kill()  # leaves the socket file behind: stale
k.wait()
check('a killed instance leaves a stale socket file', os.path.exists(stale), '')
port = free_udp_port()
health_s = os.path.join(W, 's.health.json')
s1 = start(['-i', f'udp:{port}', '--unix-socket', stale, '--no-stdout', '--health', health_s])
wait_for_socket(s1, stale)  # a probe connection: it counts among the accepted clients
clients = []
for _ in range(65):
    c = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    c.connect(stale)  # a refused connect would raise: the stale file was not replaced
    clients.append(c)
check('stale socket (nobody listens) replaced: clients connect', s1.poll() is None, f'{len(clients)} clients')
time.sleep(0.5)
# Someone removes S and a second instance creates its own S: the first must not remove it at exit.
os.unlink(stale)
port2 = free_udp_port()
s2 = start(['-i', f'udp:{port2}', '--unix-socket', stale, '--no-stdout'])
wait_for_socket(s2, stale)
rc, _, err = finish(s1)
hs = load(health_s)
o = hs['output']
# 66 connections in all: the readiness probe and 65 clients; nothing is published, so none is lost.
check('clients beyond the limit (64) refused and counted', o['clients_accepted'] == 64 and o['clients_refused'] == 2,
      f"accepted {o['clients_accepted']}, refused {o['clients_refused']}")
check("at exit the first leaves the second's socket file (not the one it created)", rc == 0 and os.path.exists(stale), '')
c = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
c.connect(stale)
c.close()
rc, _, _ = finish(s2)
check("the second's socket still served, removed at its exit", rc == 0 and not os.path.exists(stale), '')
for c in clients:
    c.close()
with open(os.path.join(W, 'plain.sock'), 'w') as f:
    f.write('not a socket\n')
rc, _, err = run([U, 'stream', '-m', 'm.model', '-i', 'clean.txt', '--unix-socket', 'plain.sock'])
check('a file that is not a socket at the path: refused, left alone', rc != 0 and 'plain.sock: exists and is not a socket' in err
      and open(os.path.join(W, 'plain.sock')).read() == 'not a socket\n', err.strip()[-200:])

print('== SIGHUP is a clean stop, like SIGTERM')
health = os.path.join(W, 'hup.health.json')
svc = start(['-i', '-', '--health', health], stdin=subprocess.PIPE)
svc.stdin.write(text)
svc.stdin.flush()
early = read_lines(svc.stdout.fileno(), len(clean)).decode()
rc, out, err = finish(svc, signal.SIGHUP)
out = early + out
h = load(health)
check('SIGHUP: exit 0, health written, every recognition delivered', rc == 0 and h['type'] == 'health' and h['stop'] == 'SIGHUP'
      and labels(out) == clean and h['output']['stdout_lines_written'] == len(clean)
      and h['output']['stdout_lines_undelivered'] == 0, f"rc {rc}, stop {h['stop']!r}, {len(labels(out))} strides")

print('== failed writes')
health = os.path.join(W, 'full.health.json')
with open('/dev/full', 'wb') as full:
    p = subprocess.run([U, 'stream', '-m', 'm.model', '-i', 'clean.txt', '--health', health], stdout=full, stderr=subprocess.PIPE,
                       cwd=W, timeout=60)
err = p.stderr.decode()
h = load(health)
o = h['output']
check('stream > /dev/full: non-zero exit and a message', p.returncode != 0
      and 'standard output: cannot write: No space left on device' in err, f'rc {p.returncode}: {err.strip()[-200:]}')
check('... the health report says nothing was delivered', o['stdout_lines_written'] == 0 and o['stdout_lines_undelivered'] >= 1
      and o['stdout_error'] == 'No space left on device' and h['stop'] == 'stdout write failed',
      f"written {o['stdout_lines_written']}, undelivered {o['stdout_lines_undelivered']}, error {o['stdout_error']!r}")

health = os.path.join(W, 'pipe.health.json')
svc = start(['-i', '-', '--health', health], stdin=subprocess.PIPE)
svc.stdin.write(text)
svc.stdin.flush()
first = [svc.stdout.readline() for _ in range(2)]
svc.stdout.close()  # the reader goes away, as `head -n 2` does
try:
    for _ in range(20):
        svc.stdin.write(text)
        svc.stdin.flush()
        if svc.poll() is not None:
            break
        time.sleep(0.05)
    svc.stdin.close()
except BrokenPipeError:
    pass
rc = svc.wait(30)
err = svc.stderr.read().decode()
h = load(health)
o = h['output']
check('reader went away (EPIPE): stops, exit 0 (documented), health says what was delivered', rc == 0 and h['stop'] == 'stdout closed'
      and o['stdout_error'] == 'Broken pipe' and o['stdout_lines_written'] >= 2 and o['stdout_lines_undelivered'] >= 1
      and 'standard output was closed by its reader' in err and all(x.startswith(b'{"stride"') for x in first),
      f"rc {rc}, stop {h['stop']!r}, written {o['stdout_lines_written']}, undelivered {o['stdout_lines_undelivered']}")

health = os.path.join(W, 'limit.health.json')
with open(health, 'w') as f:
    f.write('old\n')


def small_files():
    resource.setrlimit(resource.RLIMIT_FSIZE, (1024, 1024))  # the health report is about 2 KB


p = subprocess.run([U, 'stream', '-m', 'm.model', '-i', 'clean.txt', '--health', health], capture_output=True, cwd=W, timeout=60,
                   preexec_fn=small_files)
err = p.stderr.decode()
check('health file not writable at exit (file-size limit): non-zero exit, a message, old file intact', p.returncode != 0
      and 'the health report was not written' in err and 'limit.health.json' in err and open(health).read() == 'old\n'
      and labels(p.stdout.decode()) == clean, f'rc {p.returncode}: {err.strip()[-240:]}')
check('... and no temporary file left beside it', not [n for n in os.listdir(W) if n.startswith('.limit.health.json')], '')

rc, out, err = run([U, 'stream', '-m', 'm.model', '-i', 'clean.txt', '--health', os.path.join(W, 'no', 'such', 'h.json')])
check('health file in a folder that does not exist: refused at start-up', rc != 0 and 'h.json' in err and out == '',
      err.strip()[-200:])

print('== names in the JSON lines are escaped by the JSON writer')
# A model whose surface name holds quotes (allowed by the name rule): edited, and
# resealed with the header's size and CRC-32 (docs/formats.md, "Model file").
import zlib
with open(os.path.join(W, 'm.model'), 'rb') as f:
    header, payload = f.read().split(b'\n', 1)
doc = json.loads(payload)
odd = 'oak "white", old'
doc['classes'][doc['classes'].index('hard_smooth_wood')] = odd
body = json.dumps(doc, indent=1).encode()
magic, version, kind = header.split(b' ')[:3]
with open(os.path.join(W, 'odd.model'), 'wb') as f:
    f.write(b' '.join([magic, version, kind, str(len(body)).encode(), f'{zlib.crc32(body):08x}'.encode()]) + b'\n' + body)
rc, out, err = run([U, 'stream', '-m', 'odd.model', '-i', 'clean.txt'])
try:
    recs = [json.loads(x) for x in out.splitlines() if x.strip()]
except json.JSONDecodeError as e:
    recs = None
    err += f' (not JSON: {e})'
check('a surface named with quotes: every line is JSON, the name intact',
      rc == 0 and recs is not None and len(recs) == len(clean) and any(r['label'] == odd for r in recs)
      and all(odd in r['probabilities'] for r in recs), f'rc {rc}: {err.strip()[-200:]}')

print(f'PASS: stream_hostile_test.py ({len(CHECKS)} checks)')
subprocess.run(['rm', '-rf', W])
