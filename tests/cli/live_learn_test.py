#!/usr/bin/python3
"""Learning a terrain live (docs/open_set.md, "Learning live"): `underfoot stream` on a recipe model
takes `!learn NAME [SECONDS]`, `!learn-end`, `!learn-cancel` and `!forget NAME` control lines on its
input. On the simulated walks, with the foot-force preset trained without one surface:

1. `!learn NEW 20` before a walk's first sample learns from the same windows as
   `underfoot learn --seconds 20` on that walk: the model written by --model-out is the same file,
   byte for byte;
2. `!learn NEW 300` then the rest of that walk and another walk of NEW: the other walk is
   recognised as NEW (at least 80 % of its strides); after `!forget NEW` never again;
3. bad commands (nothing to end, a recipe class forgotten, a bad name, bad seconds, no command at
   all) answer with an error event naming the command, and the stream goes on;
4. the health report counts what was learned, forgotten and refused.

Usage: /usr/bin/python3 tests/cli/live_learn_test.py <path-to-underfoot> <repository root>
"""
import filecmp
import json
import os
import shutil
import subprocess
import sys
import tempfile

if len(sys.argv) != 3:
    print(__doc__, file=sys.stderr)
    sys.exit(2)
U, ROOT = os.path.realpath(sys.argv[1]), os.path.realpath(sys.argv[2])
NEW = 'soft_rough_foam'
W = tempfile.mkdtemp(prefix='underfoot_live_learn_')


def run(*args, stdin=None):
    r = subprocess.run([U, '-q', *args], cwd=W, capture_output=True, text=True, input=stdin)
    if r.returncode != 0:
        sys.exit(f'FAIL: underfoot {" ".join(args)} exited {r.returncode}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}')
    return r.stdout


def walk(name, header=True):
    lines = open(os.path.join(W, 'walks', NEW, name)).read().splitlines(keepends=True)
    return ''.join(lines if header else lines[1:])


def segments(out):
    """The lines of a stream's output, cut at each clock reset: per segment the labels and events."""
    segs = [{'labels': [], 'events': []}]
    for line in out.splitlines():
        j = json.loads(line)
        if j.get('event') == 'clock_reset':
            segs.append({'labels': [], 'events': []})
        elif 'event' in j:
            segs[-1]['events'].append(j)
        else:
            segs[-1]['labels'].append(j['label'])
    return segs


try:
    run('simulate', 'foot_force', '--dataset', 'walks')
    recipe = open(os.path.join(ROOT, 'recipes', 'foot_force_strides.toml')).read().splitlines(keepends=True)
    recipe = ''.join(l for l in recipe if not l.startswith(('# underfoot-checksum', 'sealed')))
    assert f'"{NEW}", ' in recipe
    open(os.path.join(W, 'without.toml'), 'w').write(recipe.replace(f'"{NEW}", ', ''))
    run('train', '--recipe', 'without.toml', '--data', 'walks', '-o', 'm.model')

    # 1. Live from the start = learn --seconds.
    shutil.copy(os.path.join(W, 'm.model'), os.path.join(W, 'batch.model'))
    run('learn', '-m', 'batch.model', '--label', NEW, '-i', f'feet=walks/{NEW}/walk_00.csv', '--seconds', '20')
    out = run('stream', '-m', 'm.model', '-i', '-', '--model-out', 'live.model',
              stdin=f'!learn {NEW} 20\n' + walk('walk_00.csv'))
    events = [e for s in segments(out) for e in s['events']]
    assert [e['event'] for e in events] == ['learning', 'learned'], events
    assert events[1]['class'] == NEW and events[1]['windows'] > 0 and events[1]['saved'] == 'live.model', events[1]
    assert filecmp.cmp(os.path.join(W, 'live.model'), os.path.join(W, 'batch.model'), shallow=False), \
        'the model learned live differs from learn --seconds 20'
    print(f'   ok: !learn {NEW} 20 at the start = learn --seconds 20 ({events[1]["windows"]} strides), the same file')

    # 2. Learn, recognise another walk, forget; 3. bad commands on the way.
    text = (f'!learn {NEW} 300\n' + walk('walk_00.csv') + '!learn-end\n' + '!forget hard_smooth_wood\n' +
            '!learn gravel\n!learn-cancel\n' + '!learn ../up\n!learn gravel 0\n!bogus line\n' +
            walk('walk_01.csv', header=False) +
            f'!forget {NEW}\n' + walk('walk_01.csv', header=False))
    out = run('stream', '-m', 'm.model', '-i', '-', '--health', 'h.json', stdin=text)
    segs = segments(out)
    assert len(segs) == 3, [len(s['labels']) for s in segs]
    learn, other, forgot = segs
    kinds = [e['event'] for e in learn['events']]
    assert kinds[:2] == ['learning', 'learned'], kinds
    errors = [e for e in learn['events'] if e['event'] == 'error']
    want = ['!learn-end: nothing is being learned', 'one of the recipe\'s own classes', 'only letters, digits',
            'the seconds must be a number in (0, 3600]', 'is not a command']
    assert len(errors) == 5 and all(w in e['message'] for w, e in zip(want, errors)), errors
    assert [e['command'] for e in errors] == ['!learn-end', '!forget hard_smooth_wood', '!learn ../up',
                                              '!learn gravel 0', '!bogus line'], errors
    assert 'learn_cancelled' in kinds, kinds
    recall = other['labels'].count(NEW) / len(other['labels'])
    assert recall >= 0.8, recall
    assert [e['event'] for e in other['events']] == ['forgot'], other['events']
    assert NEW not in forgot['labels'] and len(forgot['labels']) == len(other['labels']), forgot['labels'][:5]
    h = json.load(open(os.path.join(W, 'h.json')))['learning']
    assert h['learned'] == 1 and h['forgotten'] == 1 and h['command_errors'] == 5 and h['learning'] is None, h
    assert NEW not in h['classes'], h
    print(f'   ok: learned from {learn["events"][1]["windows"]} strides (300 s) of one walk, the other walk '
          f'recognised as {NEW} on {100 * recall:.1f} % of {len(other["labels"])} strides; after !forget on none; '
          f'5 bad commands answered with an error event each')
    print('PASS')
finally:
    shutil.rmtree(W, ignore_errors=True)
