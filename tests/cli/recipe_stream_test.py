#!/usr/bin/python3
"""One check per bad-input row of docs/stream.md ("Bad-input policy", "Recipe models"), through
`underfoot stream -m M` with a recipe model, and the parity of the stream with `underfoot predict`.

A quick model is trained on BorealTC (recipes/borealtc.toml, --quick). Its recorded runs are then
streamed clean and with one kind of bad input at a time: one input per stream (files) or one shared
input whose lines start with the stream name. Each run's health counters (--health), notices
({"event":...} lines) and windows are compared with what the policy says. Where the bad input is
only dropped, the windows must be exactly those of `underfoot predict` on the clean files (labels,
probabilities, smoothed probabilities, start and end times and views, compared as parsed doubles).

Usage: /usr/bin/python3 tests/cli/recipe_stream_test.py <path-to-underfoot> <repo-root>
Exit 77 (skip) when ../shared/data/borealtc_husky is not beside the repository.
"""
import csv
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

if len(sys.argv) != 3:
    print(__doc__, file=sys.stderr)
    sys.exit(2)
U = os.path.realpath(sys.argv[1])
ROOT = os.path.realpath(sys.argv[2])
DATA = os.path.join(ROOT, '..', 'shared', 'data', 'borealtc_husky')
if not os.path.isdir(DATA):
    print(f'SKIP: {DATA} is missing (CI puts ../shared beside the clone)')
    sys.exit(77)
W = tempfile.mkdtemp(prefix='underfoot_recipe_stream_')
M = os.path.join(W, 'm.model')
CHECKS = []
T0 = time.monotonic()


def fail(msg):
    print(f'FAIL: {msg}', file=sys.stderr)
    print(f'(work directory kept: {W})', file=sys.stderr)
    sys.exit(1)


def check(row, ok, detail=''):
    CHECKS.append((row, bool(ok)))
    print(f"   {'ok  ' if ok else 'FAIL'} {row}: {detail}", flush=True)


def run(cmd, timeout=300):
    p = subprocess.run(cmd, capture_output=True, timeout=timeout, cwd=W)
    return p.returncode, p.stdout.decode('utf-8', 'replace'), p.stderr.decode('utf-8', 'replace')


# ---- Files ------------------------------------------------------------------------------------------
def read_csv(path):
    """(header, rows): every cell as the text in the file, so that nothing is rounded on the way."""
    with open(path, newline='') as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def write(name, text):
    path = os.path.join(W, name)
    with open(path, 'w') as f:
        f.write(text)
    return path


def lines_of(rows):
    return ''.join(','.join(r) + '\n' for r in rows)


def csv_file(name, header, rows):
    return write(name, lines_of([header] + rows))


def shared_text(items):
    """items: (stream, row) in the order they are sent."""
    return ''.join(f"{s},{','.join(r)}\n" for s, r in items)


def merged(*streams):
    """(stream, row) of several (name, rows) in time order (ties: the order given)."""
    items = []
    for k, (name, rows) in enumerate(streams):
        items += [(float(r[0]), k, i, name, r) for i, r in enumerate(rows)]
    items.sort(key=lambda x: x[:3])
    return [(name, r) for _, _, _, name, r in items]


def insert_after(rows, k, extra):
    """rows as lines, with the raw line(s) `extra` after data row k."""
    return lines_of(rows[:k + 1]) + extra + lines_of(rows[k + 1:])


# ---- The two commands ---------------------------------------------------------------------------------
def predict(name, inputs):
    """`underfoot predict -m M -i stream=file ... --json F`: its JSON."""
    out = os.path.join(W, f'{name}.predict.json')
    cmd = [U, 'predict', '-m', M, '--json', out]
    for s, path in inputs.items():
        cmd += ['-i', f'{s}={path}']
    rc, _, err = run(cmd)
    if rc != 0:
        fail(f'{name}: predict exited {rc}: {err[-2000:]}')
    with open(out) as f:
        return json.load(f)


def stream(name, inputs, extra=()):
    """`underfoot stream -m M --input ... --health H`: (windows, notices, health, stderr)."""
    health = os.path.join(W, f'{name}.health.json')
    cmd = [U, 'stream', '-m', M, '--health', health, *extra]
    for spec in inputs:
        cmd += ['--input', spec]
    rc, out, err = run(cmd)
    if rc != 0:
        fail(f'{name}: stream exited {rc}: {err[-2000:]}')
    windows, notices = [], []
    for line in out.splitlines():
        r = json.loads(line)
        (notices if 'event' in r else windows).append(r)
    with open(health) as f:
        h = json.load(f)
    return windows, notices, h, err


def same_windows(pred, live):
    """(equal, detail): the predict windows (a list, or a predict JSON) against the stream's."""
    if isinstance(pred, dict):
        pred = pred['windows']
    if len(pred) != len(live):
        return False, f'{len(live)} windows streamed, predict has {len(pred)}'
    for a, b in zip(pred, live):
        pairs = [('window', a['window'], b['window']), ('start_s', float(a['start_s']), float(b['start_s'])),
                 ('end_s / time_s', float(a['end_s']), float(b['time_s'])), ('view', a['view'], b['view']),
                 ('label', a['label'], b['label']), ('smoothed_label', a['smoothed_label'], b['smoothed_label'])]
        for key in ('probabilities', 'smoothed'):
            pa = {k: float(v) for k, v in a[key].items()}
            pb = {k: float(v) for k, v in b[key].items()}
            pairs.append((key, pa, pb))
        for what, x, y in pairs:
            if x != y:
                return False, f'window {a["window"]}: {what} {x!r} (predict) vs {y!r} (stream)'
    views = {}
    for w in live:
        views[w['view']] = views.get(w['view'], 0) + 1
    return True, f'{len(live)} windows equal ({", ".join(f"{n} {v}" for v, n in sorted(views.items()))})'


def inp(h, stream_name):
    return next(i for i in h['inputs'] if i['stream'] == stream_name)


def rec(h, stream_name):
    return next(s for s in h['recognizer']['streams'] if s['name'] == stream_name)


BAD_KEYS = ('wrong_field_count', 'not_a_number', 'non_finite', 'unknown_stream', 'bad_header')
DROP_KEYS = ('non_finite', 'not_increasing', 'duplicate', 'overflow_dropped', 'after_end')


def counts(i, **expected):
    """Input counters: the named ones equal `expected`, every other bad-line counter is 0, and the
    lines add up (lines == samples + header_lines + bad_lines + skipped_lines)."""
    want = {k: 0 for k in BAD_KEYS + ('overlong_lines', 'cut', 'skipped_lines')}
    want.update(expected)
    got = {k: i[k] for k in want}
    ok = got == want and i['bad_lines'] == sum(i[k] for k in BAD_KEYS) and \
        i['lines'] == i['samples'] + i['header_lines'] + i['bad_lines'] + i['skipped_lines']
    nonzero = {k: v for k, v in got.items() if v}
    return ok, f"{i['stream']}: lines {i['lines']} = samples {i['samples']} + header {i['header_lines']} + bad " \
               f"{i['bad_lines']} + skipped {i['skipped_lines']}; {nonzero or 'no bad line'}" + \
               ('' if got == want else f' (expected {want})')


def drops(s, **expected):
    """Recognizer stream counters: the named drops equal `expected`, every other drop is 0."""
    want = {k: 0 for k in DROP_KEYS}
    want.update(expected)
    got = {k: s[k] for k in want}
    return got == want, f"{s['name']}: {s['samples']} accepted, drops {got}" + ('' if got == want else f' (expected {want})')


def all_ok(*results):
    return all(ok for ok, _ in results), '; '.join(d for _, d in results)


# ---- Setup ----------------------------------------------------------------------------------------------
print('== train a quick recipe model on BorealTC', flush=True)
t = time.monotonic()
rc, _, err = run([U, 'train', '--recipe', os.path.join(ROOT, 'recipes', 'borealtc.toml'), '--data', DATA, '-o', M, '--quick'])
if rc != 0:
    fail(f'train --recipe exited {rc}: {err[-2000:]}')
print(f'   trained in {time.monotonic() - t:.1f} s', flush=True)

WHEEL = os.path.join(DATA, 'ICE', 'pro_02.csv')
IMU = os.path.join(DATA, 'ICE', 'imu_02.csv')
MIXED = os.path.join(DATA, 'MIXED', 'pro_00.csv')
wh, wr = read_csv(WHEEL)
ih, ir = read_csv(IMU)
assert wh == ['time', 'curL', 'curR', 'velL', 'velR'] and ih == ['time', 'wx', 'wy', 'wz', 'ax', 'ay', 'az'], (wh, ih)
P = predict('ice02', {'wheel': WHEEL, 'imu': IMU})
P_wheel = predict('ice02_wheel', {'wheel': WHEEL})
assert len(P['windows']) > 500 and P['view_windows']['full'] > 500, P['view_windows']

# ---- Parity ----------------------------------------------------------------------------------------------
print('\n== parity: the stream over a run\'s recorded files gives the windows of predict', flush=True)
w, n, h, _ = stream('ice02', [f'wheel={WHEEL}', f'imu={IMU}'])
ok, d = same_windows(P, w)
r = h['recognizer']
check('parity: ICE/02, wheel and imu inputs (pro_02.csv + imu_02.csv)',
      ok and not n and r['windows'] == len(w) and r['view_windows'] == P['view_windows'] and
      r['clock_samples'] == P['clock']['samples'] and r['skipped_invalid'] == P['windows_skipped_invalid'] and
      inp(h, 'wheel')['samples'] == len(wr) and inp(h, 'imu')['samples'] == len(ir) and
      all(i['header_lines'] == 1 and i['bad_lines'] == 0 for i in h['inputs']), d)

PM = predict('mixed', {'wheel': MIXED})
w, n, h, _ = stream('mixed', [f'wheel={MIXED}'])
ok, d = same_windows(PM, w)
check('parity: MIXED/00, the wheel input alone (pro_00.csv; no imu: the required view)',
      ok and not n and h['recognizer']['view_windows'] == PM['view_windows'] and PM['view_windows']['required'] > 10000 and
      rec(h, 'imu')['silences'] == 0, d)

# The shared input: every line starts with its stream's name; a header line per stream.
SHARED = merged(('wheel', wr), ('imu', ir))
shared_clean = shared_text([('wheel', wh), ('imu', ih)] + SHARED)
w, n, h, _ = stream('shared', [write('shared.csv', shared_clean)])
ok, d = same_windows(P, w)
check('parity: one shared input (lines "wheel,..." and "imu,..." in time order, a header line each)',
      ok and not n and all_ok(counts(h['inputs'][0], header_lines=2))[0] and h['inputs'][0]['samples'] == len(wr) + len(ir), d)

# ---- Header lines ------------------------------------------------------------------------------------------
print('\n== header lines', flush=True)
perm_w = [0, 4, 2, 1, 3]          # time, velR, curR, curL, velL
perm_i = [5, 0, 6, 3, 1, 2, 4]    # ay, time, az, ax, wx, wy, wz
pw = csv_file('perm_wheel.csv', [wh[k] for k in perm_w], [[r[k] for k in perm_w] for r in wr])
pi = csv_file('perm_imu.csv', [ih[k] for k in perm_i], [[r[k] for k in perm_i] for r in ir])
w, n, h, _ = stream('perm', [f'wheel={pw}', f'imu={pi}'])
ok, d = same_windows(P, w)
check('header line: columns read by name, in another order than the recipe\'s',
      ok and all(i['header_lines'] == 1 and i['bad_lines'] == 0 for i in h['inputs']), d)

nw = write('nohead_wheel.csv', lines_of(wr))
ni = write('nohead_imu.csv', lines_of(ir))
w, n, h, _ = stream('nohead', [f'wheel={nw}', f'imu={ni}'])
ok, d = same_windows(P, w)
check('no header line: time and the channels in the recipe\'s order',
      ok and all(i['header_lines'] == 0 and i['bad_lines'] == 0 and i['lines'] == i['samples'] for i in h['inputs']), d)

short = csv_file('short_header.csv', wh[:4], [r[:4] for r in wr])   # no velR
w, n, h, err = stream('short_header', [f'wheel={short}', f'imu={IMU}'])
i = inp(h, 'wheel')
ok, d = counts(i, bad_header=1, wrong_field_count=len(wr))
check('header line without a channel the model needs: counted (bad_header), its lines then do not fit (wrong_field_count)',
      ok and i['samples'] == 0 and i['header_lines'] == 0 and not w and h['recognizer']['clock_samples'] == 0 and
      'short_header.csv:1: header of stream wheel: no column "velR"' in err, d)

late_header = write('late_header.csv', lines_of(wr[:10]) + ','.join(wh) + '\n' + lines_of(wr[10:]))
w, n, h, err = stream('late_header', [f'wheel={late_header}', f'imu={ni}'])
ok, d = counts(inp(h, 'wheel'), not_a_number=1)
ok2, d2 = same_windows(P, w)
check('header line after the first line: not a header any more (not_a_number), skipped', ok and ok2 and
      'late_header.csv:11: field 1: "time" is not a number; line skipped' in err, f'{d}; {d2}')

# ---- Times within one stream ---------------------------------------------------------------------------------
print('\n== times within one stream', flush=True)
k_w, k_i = 100, 2000
back_w = ','.join([wr[k_w - 5][0]] + wr[k_w][1:]) + '\n'          # a time 5 samples back
back_i = ','.join([ir[k_i - 50][0]] + ir[k_i][1:]) + '\n'
bw = write('back_wheel.csv', ','.join(wh) + '\n' + insert_after(wr, k_w, back_w))
bi = write('back_imu.csv', ','.join(ih) + '\n' + insert_after(ir, k_i, back_i))
w, n, h, _ = stream('back', [f'wheel={bw}', f'imu={bi}'])
ok, d = same_windows(P, w)
check('non-monotonic time (a sample older than the previous one): dropped, counted (not_increasing)',
      ok and not n and all_ok(drops(rec(h, 'wheel'), not_increasing=1), drops(rec(h, 'imu'), not_increasing=1))[0] and
      rec(h, 'wheel')['samples'] == len(wr) and rec(h, 'imu')['samples'] == len(ir),
      f"{d}; {all_ok(drops(rec(h, 'wheel'), not_increasing=1), drops(rec(h, 'imu'), not_increasing=1))[1]}")

dup_w = ','.join([wr[k_w][0], '99', '99', '9', '9']) + '\n'        # the same time, other values
dup_i = ','.join([ir[k_i][0]] + ['7'] * 6) + '\n'
dw = write('dup_wheel.csv', ','.join(wh) + '\n' + insert_after(wr, k_w, dup_w))
di = write('dup_imu.csv', ','.join(ih) + '\n' + insert_after(ir, k_i, dup_i))
w, n, h, _ = stream('dup', [f'wheel={dw}', f'imu={di}'])
ok, d = same_windows(P, w)
res = all_ok(drops(rec(h, 'wheel'), duplicate=1), drops(rec(h, 'imu'), duplicate=1))
check('duplicate time (the previous sample\'s time again): the first one kept, the repeat dropped (duplicate)',
      ok and not n and res[0], f'{d}; {res[1]}')

# ---- Streams late or out of order against each other -------------------------------------------------------------
print('\n== one stream\'s lines in bursts ahead of the other\'s (a shared input, sent in this order)', flush=True)
ALL = [(float(r[0]), k, name, r) for k, (name, rows) in enumerate((('wheel', wr), ('imu', ir))) for r in rows]


def bursts(ahead, block_s):
    """The lines of `ahead` sent one block (block_s seconds of its samples) before the other's."""
    def key(item):
        t, k, name, _ = item
        b = math.floor(t / block_s)
        return (b - 1, 0, t, k) if name == ahead else (b, 1, t, k)
    return shared_text([('wheel', wh), ('imu', ih)] + [(name, r) for _, _, name, r in sorted(ALL, key=key)])


def lead(ahead, block_s):
    """The most the `ahead` stream's newest sample leads the other's, over the replay."""
    newest = {'wheel': -math.inf, 'imu': -math.inf}
    most = 0.0
    for line in bursts(ahead, block_s).splitlines()[2:]:
        name, t = line.split(',')[:2]
        newest[name] = float(t)
        other = 'imu' if ahead == 'wheel' else 'wheel'
        if newest[other] > -math.inf:
            most = max(most, newest[ahead] - newest[other])
    return most


w, n, h, _ = stream('imu_ahead', [write('imu_ahead.csv', bursts('imu', 5.0))])
ok, d = same_windows(P, w)
check('imu lines in 5 s bursts ahead of the wheel\'s: buffered, the same windows as predict',
      ok and not n and all(drops(s)[0] for s in h['recognizer']['streams']), f'{d}; imu leads by up to {lead("imu", 5.0):.2f} s')
w, n, h, _ = stream('wheel_ahead', [write('wheel_ahead.csv', bursts('wheel', 0.45))])
ok, d = same_windows(P, w)
check('wheel (required) lines up to 0.9 s ahead of the imu\'s, under --optional-timeout (1 s): the same windows as predict',
      ok and not n and rec(h, 'imu')['silences'] == 0, f'{d}; wheel leads by up to {lead("wheel", 0.45):.2f} s')
w, n, h, _ = stream('wheel_ahead_3s', [write('wheel_ahead_3s.csv', bursts('wheel', 3.0))], ['--optional-timeout', '7'])
ok, d = same_windows(P, w)
check('wheel lines up to 6 s ahead with --optional-timeout 7: waited for, the same windows as predict',
      ok and not n and rec(h, 'imu')['silences'] == 0, f'{d}; wheel leads by up to {lead("wheel", 3.0):.2f} s')
w, n, h, _ = stream('wheel_ahead_3s_default', [write('wheel_ahead_3s.csv', bursts('wheel', 3.0))])
silent = [x for x in n if x['event'] == 'stream_silent']
back = [x for x in n if x['event'] == 'stream_back']
times_equal = [x['time_s'] for x in w] == [x['end_s'] for x in P['windows']]
check('wheel lines up to 6 s ahead, default --optional-timeout: the late imu counts as silent (stream_silent / '
      'stream_back), those windows use the required view; every window position still classified',
      len(silent) == rec(h, 'imu')['silences'] > 0 and len(back) == len(silent) and times_equal and
      h['recognizer']['view_windows']['required'] > P['view_windows']['required'] and
      all(x['stream'] == 'imu' for x in n),
      f"{len(silent)} stream_silent, {len(back)} stream_back, views {h['recognizer']['view_windows']}, "
      f"window times {'equal' if times_equal else 'DIFFER'}")

# ---- Clock jump -------------------------------------------------------------------------------------------------
print('\n== clock jump (a device rebooted: every time after it is 1000 s later)', flush=True)
T_CUT, JUMP = 20.0, 1000.0


def shifted(rows):
    return [[repr(float(r[0]) + JUMP)] + r[1:] for r in rows]


w1 = [r for r in wr if float(r[0]) < T_CUT]
w2 = [r for r in wr if float(r[0]) >= T_CUT]
i1 = [r for r in ir if float(r[0]) < T_CUT]
i2 = [r for r in ir if float(r[0]) >= T_CUT]
jw = csv_file('jump_wheel.csv', wh, w1 + shifted(w2))
ji = csv_file('jump_imu.csv', ih, i1 + shifted(i2))
P1 = predict('before_jump', {'wheel': csv_file('w1.csv', wh, w1), 'imu': csv_file('i1.csv', ih, i1)})
P2 = predict('after_jump', {'wheel': csv_file('w2.csv', wh, shifted(w2)), 'imu': csv_file('i2.csv', ih, shifted(i2))})
w, n, h, _ = stream('jump', [f'wheel={jw}', f'imu={ji}'])
ok, d = same_windows(P1['windows'] + P2['windows'], w)
first_after = min(float(shifted(w2)[0][0]), float(shifted(i2)[0][0]))
check('clock jump (> --clock-jump, default max(10 s, 10 windows) = 17 s): one clock_reset notice and counter; the clock '
      'restarts: the windows of predict on the part before plus predict on the part after',
      ok and h['recognizer']['clock_resets'] == 1 and len(n) == 1 and n[0]['event'] == 'clock_reset' and
      n[0]['time_s'] == first_after and n[0]['previous_s'] in (float(w1[-1][0]), float(i1[-1][0])) and
      all(drops(s)[0] for s in h['recognizer']['streams']),
      f"{d}; notices {n}")
P1w = predict('before_jump_wheel', {'wheel': os.path.join(W, 'w1.csv')})
P2w = predict('after_jump_wheel', {'wheel': os.path.join(W, 'w2.csv')})
w, n, h, _ = stream('jump_wheel_only', [f'wheel={jw}'])
ok, d = same_windows(P1w['windows'] + P2w['windows'], w)
check('clock jump on the wheel alone (no imu input): one clock_reset, and the stream without an input is not waited '
      'for afterwards (no stream_silent)',
      ok and h['recognizer']['clock_resets'] == 1 and [x['event'] for x in n] == ['clock_reset'] and
      rec(h, 'imu')['silences'] == 0, f'{d}; notices {[x["event"] for x in n]}')

# ---- Bad lines ----------------------------------------------------------------------------------------------------
print('\n== bad lines: each counted in one counter, skipped; the windows are those of the clean files', flush=True)


def bad_lines_case(row, wheel_extra, imu_extra, message, **expected):
    """Lines inserted into the wheel and imu files (after data rows 100 and 2000)."""
    bw = write('bad_wheel.csv', ','.join(wh) + '\n' + insert_after(wr, k_w, wheel_extra))
    bi = write('bad_imu.csv', ','.join(ih) + '\n' + insert_after(ir, k_i, imu_extra))
    w, n, h, err = stream('bad', [f'wheel={bw}', f'imu={bi}'])
    ok, d = same_windows(P, w)
    res = all_ok(counts(inp(h, 'wheel'), **expected), counts(inp(h, 'imu'), **expected))
    check(row, ok and res[0] and not n and message in err and
          inp(h, 'wheel')['samples'] == len(wr) and inp(h, 'imu')['samples'] == len(ir), f'{d}; {res[1]}')


bad_lines_case('NaN and Inf values (nan, inf, -Infinity, NaN time): non_finite',
               f"{wr[k_w][0]},nan,1,2,3\n{wr[k_w][0]},1,inf,2,3\n",
               f"{ir[k_i][0]},1,2,3,4,5,-Infinity\nNaN,1,2,3,4,5,6\n",
               'bad_wheel.csv:103: field 2: nan is not a finite value; line skipped', non_finite=2)
bad_lines_case('wrong number of fields (one short, one long): wrong_field_count',
               f"{wr[k_w][0]},1,2,3\n{wr[k_w][0]},1,2,3,4,5\n",
               f"{ir[k_i][0]},1,2,3,4,5\n{ir[k_i][0]},1,2,3,4,5,6,7\n",
               'bad_wheel.csv:103: 4 fields where stream wheel has 5 (its header); line skipped', wrong_field_count=2)
bad_lines_case('a field that is not a number (text, an empty field, binary garbage): not_a_number',
               f"{wr[k_w][0]},1,x,3,4\n{wr[k_w][0]},1,,3,4\n",
               f"{ir[k_i][0]},1,2,\x01\x7f,4,5,6\n{ir[k_i][0]}z,1,2,3,4,5,6\n",
               'bad_wheel.csv:103: field 3: "x" is not a number; line skipped', not_a_number=2)
bad_lines_case('empty and comment lines (also "\\r\\n" alone): skipped, counted (skipped_lines)', "\n# a comment\n\r\n",
               "#\n\r\n#,1,2\n", 'stream:', skipped_lines=3)
w_ = write('long_wheel.csv', ','.join(wh) + '\n' + insert_after(wr, k_w, '1' * 5000 + '\n'))
w, _, h, _ = stream('overlong', [f'wheel={w_}', f'imu={IMU}'])
ok, d = same_windows(P, w)
i = inp(h, 'wheel')
check('overlong line (> 4096 bytes): discarded up to its newline (overlong_lines), not a line', ok and
      i['overlong_lines'] == 1 and i['lines'] == len(wr) + 1 and i['bad_lines'] == 0, f"{d}; overlong_lines {i['overlong_lines']}")

# A finite value so large that a window's sums overflow (1e200 squared): the windows that hold it are
# not classified (predict refuses the file); the service goes on.
huge = [r[:] for r in wr]
huge[k_w][1] = '1e200'
w, n, h, err = stream('huge', [f"wheel={csv_file('huge_wheel.csv', wh, huge)}", f'imu={IMU}'])
t_a, t_b = float(wr[k_w - 1][0]), float(wr[k_w + 1][0])   # the clock samples interpolated from it
rate = P['clock']['rate_hz']
bad_k = [k for k in range(P['clock']['samples']) if t_a < P['clock']['t0_s'] + k / rate < t_b]
hit = [x for x in P['windows'] if any(round((x['start_s'] - P['clock']['t0_s']) * rate) <= k <=
                                      round((x['end_s'] - P['clock']['t0_s']) * rate) for k in bad_k)]
kept = [x for x in P['windows'] if x not in hit]
same_raw = len(w) == len(kept) and all(
    a['window'] == b['window'] and a['label'] == b['label'] and a['view'] == b['view'] and
    {k: float(v) for k, v in a['probabilities'].items()} == {k: float(v) for k, v in b['probabilities'].items()}
    for a, b in zip(kept, w))
before = [x for x in kept if x['window'] < hit[0]['window']]
ok_before, _ = same_windows(before, w[:len(before)])
check('a finite value so large that the window sums overflow (1e200): those windows not classified (skipped_non_finite), '
      'the service goes on; every other window has predict\'s label and probabilities',
      hit and same_raw and ok_before and h['recognizer']['skipped_non_finite'] == len(hit) and
      h['recognizer']['windows'] == len(kept) and h['stop'] == 'end of input' and inp(h, 'wheel')['samples'] == len(wr),
      f"{len(hit)} windows skipped (windows {hit[0]['window']}..{hit[-1]['window']}), {len(w)} classified, the "
      f"{len(before)} before them equal in every number")

# Shared input: an unknown stream name, a line with only a stream name, a line with nothing.
items = [('wheel', wh), ('imu', ih)] + SHARED
k = len(items) // 2
text = shared_text(items[:k]) + 'gps,12.5,1,2\n' + 'wheel\n' + ',\n' + shared_text(items[k:])
w, n, h, err = stream('unknown', [write('unknown.csv', text)])
ok, d = same_windows(P, w)
res = counts(h['inputs'][0], header_lines=2, unknown_stream=2, wrong_field_count=1)
check('unknown stream name on a shared input ("gps,...", and an empty name): unknown_stream; a line with only a stream '
      'name: wrong_field_count', ok and res[0] and 'unknown.csv:' in err and '"gps" is not a stream of the model\'s recipe' in err,
      f'{d}; {res[1]}')
text = 'wheel\n' + shared_text([('wheel', wh)] + [x for x in SHARED if x[0] == 'wheel'])
w, n, h, err = stream('name_only_first', [write('name_only_first.csv', text)], ['--optional-timeout', '3600'])
ok, d = same_windows(P_wheel, w)
res = counts(h['inputs'][0], header_lines=1, wrong_field_count=1)
check('a stream\'s first line on a shared input is only its name: wrong_field_count (not a header); its header line '
      'still follows', ok and res[0] and '0 fields where stream wheel has 5' in err, f'{d}; {res[1]}')

# ---- Streams that never start or fall silent ------------------------------------------------------------------------
print('\n== streams that never start, or fall silent and come back', flush=True)
only_wheel = shared_text([('wheel', wh)] + [x for x in SHARED if x[0] == 'wheel'])
w, n, h, _ = stream('no_imu', [write('only_wheel.csv', only_wheel)])
ok, d = same_windows(P_wheel, w)
t_silent = next(float(r[0]) for r in wr if float(r[0]) - float(wr[0][0]) > 1.0)
check('optional stream (imu) that never starts, on a shared input: one stream_silent notice after --optional-timeout '
      '(1 s), then every window by the required view (the windows of predict on the wheel file alone)',
      ok and n == [{'event': 'stream_silent', 'stream': 'imu', 'time_s': t_silent, 'last_sample_s': float(wr[0][0]),
                    'view': 'required'}] and rec(h, 'imu')['silences'] == 1 and not rec(h, 'imu')['started'] and
      h['recognizer']['view_windows'] == {'full': 0, 'required': len(P_wheel['windows'])},
      f'{d}; notices {n}')

# The required stream never starts: the imu is buffered (at most 65536 samples, the oldest dropped).
imu_long, offset = [], 0.0
step = float(ir[1][0]) - float(ir[0][0])
while len(imu_long) < 70000:
    imu_long += [[repr(float(r[0]) + offset)] + r[1:] for r in ir]
    offset = float(imu_long[-1][0]) + step
w, n, h, _ = stream('no_wheel', [write('only_imu.csv', shared_text([('imu', ih)] + [('imu', r) for r in imu_long]))])
r = h['recognizer']
check('required stream (wheel) that never starts: no window, no clock sample; the imu samples counted and buffered, '
      'the oldest beyond 65536 dropped (overflow_dropped)',
      not w and not n and r['windows'] == 0 and r['clock_samples'] == 0 and not rec(h, 'wheel')['started'] and
      rec(h, 'wheel')['samples'] == 0 and rec(h, 'imu')['samples'] == len(imu_long) and
      rec(h, 'imu')['overflow_dropped'] == len(imu_long) - 65536 and h['output']['lines'] == 0,
      f"imu samples {rec(h, 'imu')['samples']}, overflow_dropped {rec(h, 'imu')['overflow_dropped']} "
      f"(= {len(imu_long)} - 65536), windows {r['windows']}")
w, n, h, _ = stream('empty_wheel', [f"wheel={write('empty_wheel.csv', ','.join(wh) + chr(10))}", f'imu={IMU}'])
check('required stream whose input has no sample (a header only): no window; the imu counted',
      not w and not n and h['recognizer']['windows'] == 0 and rec(h, 'imu')['samples'] == len(ir) and
      inp(h, 'wheel')['header_lines'] == 1, f"windows {h['recognizer']['windows']}, imu samples {rec(h, 'imu')['samples']}")

# An optional stream silent for 5 s in the middle of the run.
GAP = (20.0, 25.0)
ig = [r for r in ir if not GAP[0] < float(r[0]) < GAP[1]]
igf = csv_file('gap_imu.csv', ih, ig)
PG = predict('gap', {'wheel': WHEEL, 'imu': igf})
last_before = max(float(r[0]) for r in ig if float(r[0]) <= GAP[0])
first_after = min(float(r[0]) for r in ig if float(r[0]) >= GAP[1])
noticed = next(float(r[0]) for r in wr if float(r[0]) - last_before > 2.0)
w, n, h, _ = stream('gap', [f'wheel={WHEEL}', f'imu={igf}'], ['--optional-timeout', '2'])
ok, d = same_windows(PG, w)
views = [x['view'] for x in w]
switches = [views[0]] + [b for a, b in zip(views, views[1:]) if a != b]
check('optional stream silent 5 s (> --optional-timeout 2), then back: stream_silent when the wheel is 2 s past its last '
      'sample, stream_back at its next sample; the windows switch to "required" and back to "full", as predict',
      ok and n == [{'event': 'stream_silent', 'stream': 'imu', 'time_s': noticed, 'last_sample_s': last_before, 'view': 'required'},
                   {'event': 'stream_back', 'stream': 'imu', 'time_s': first_after}] and
      switches[:3] == ['full', 'required', 'full'] and rec(h, 'imu')['silences'] == 1 and not rec(h, 'imu')['silent'],
      f'{d}; views {" -> ".join(switches)}; notices {n}')
w, n, h, _ = stream('gap_long_timeout', [f'wheel={WHEEL}', f'imu={igf}'], ['--optional-timeout', '10'])
ok, d = same_windows(PG, w)
check('the same 5 s silence under --optional-timeout 10: waited for, no notice, the same windows', ok and not n and
      rec(h, 'imu')['silences'] == 0, d)

# A gap in the required stream: the clock samples inside it are invalid, the windows over it skipped.
wg = [r for r in wr if not GAP[0] < float(r[0]) < GAP[1]]
wgf = csv_file('gap_wheel.csv', wh, wg)
PGW = predict('gap_wheel', {'wheel': wgf, 'imu': IMU})
w, n, h, _ = stream('gap_wheel', [f'wheel={wgf}', f'imu={IMU}'])
ok, d = same_windows(PGW, w)
check('a 5 s gap in the required stream: the windows over it skipped (skipped_invalid), as predict', ok and not n and
      h['recognizer']['skipped_invalid'] == PGW['windows_skipped_invalid'] > 0,
      f"{d}; skipped_invalid {h['recognizer']['skipped_invalid']} (predict {PGW['windows_skipped_invalid']})")

# ---- Summary ---------------------------------------------------------------------------------------------------------
failed = [row for row, ok in CHECKS if not ok]
print(f'\n{len(CHECKS)} checks in {time.monotonic() - T0:.1f} s')
if failed:
    print(f'FAIL: recipe_stream_test.py: {len(failed)} check(s) failed:', file=sys.stderr)
    for row in failed:
        print(f'  - {row}', file=sys.stderr)
    print(f'(work directory kept: {W})', file=sys.stderr)
    sys.exit(1)
shutil.rmtree(W, ignore_errors=True)
print(f'PASS: recipe_stream_test.py ({len(CHECKS)} checks)')
