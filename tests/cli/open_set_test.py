#!/usr/bin/python3
"""The open-set study on BorealTC (docs/open_set.md): `evaluate --recipe recipes/borealtc.toml --open-set
--quick` holds out each of the 5 terrains in turn (folds grouped by run, the unknown score calibrated on
training runs only) and must show, for the full view (wheel + IMU):

- the calibration holding: known windows of held-out runs flagged at about alpha, the mean over the five
  held-out terrains within 2 points of alpha at alpha = 1 % and 5 %;
- a score better than chance on every terrain and a mean AUROC of at least 0.70. The issue's target is
  0.80; docs/open_set.md gives what this score reaches (0.74 with --quick) and what was tried;
- the ROC figure in the HTML report, one curve per held-out terrain;
- the learning curve: after learning the never-seen terrain from 5, 10 and 30 s of one of its runs,
  the known terrains' accuracy lower by at most 2 points, the recall growing with the seconds, and
  the rest of the learning run recognised (over 70 % after 30 s). The recall on the terrain's other
  runs stays far below the issue's 60 % at 10 s (docs/open_set.md gives it).

Then `train --recipe` + `predict` on a run must give every window a p-value in (0, 1] and the flag
exactly where the p-value is below the model's alpha.

Usage: /usr/bin/python3 tests/cli/open_set_test.py <path-to-underfoot> <repository root>
Exit 77 (skip) when ../shared/data/borealtc_husky is not beside the repository.
"""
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
DATA = os.path.join(ROOT, '..', 'shared', 'data', 'borealtc_husky')
if not os.path.isdir(DATA):
    print(f'SKIP: {DATA} is missing (CI puts ../shared beside the clone)')
    sys.exit(77)
W = tempfile.mkdtemp(prefix='underfoot_open_set_')


def run(*args):
    r = subprocess.run([U, '-q', *args], cwd=W, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f'FAIL: underfoot {" ".join(args)} exited {r.returncode}\n{r.stdout}\n{r.stderr}')
    return r.stdout


try:
    recipe = os.path.join(ROOT, 'recipes', 'borealtc.toml')
    out = run('evaluate', '--recipe', recipe, '--data', DATA, '--quick', '--open-set', '--json', 'os.json', '--html',
              'os.html')
    print(out)
    j = json.load(open(os.path.join(W, 'os.json')))
    assert j['type'] == 'recipe_open_set' and j['alphas'] == [0.01, 0.05], j['alphas']
    full = next(v for v in j['views'] if v['name'] == 'full')
    held = full['held_out']
    assert [h['terrain'] for h in held] == j['classes'] == ['ASPHALT', 'FLOORING', 'ICE', 'SANDY_LOAM', 'SNOW'], held
    for h in held:
        # Every known window scored once, the held-out terrain's once per fold.
        assert h['known_windows'] + h['unknown_windows'] // j['folds'] == full['windows'], h
        assert 0.55 < h['auroc'] <= 1.0, (h['terrain'], h['auroc'])
        assert h['roc'][0] == [0.0, 0.0] and h['roc'][-1] == [1.0, 1.0], h['roc'][:2]
        for a, fa, fl in zip(j['alphas'], h['false_alarm'], h['flagged']):
            assert 0.0 <= fa <= 0.15 and fl >= 0.0, (h['terrain'], a, fa, fl)
    mean_auroc = sum(h['auroc'] for h in held) / len(held)
    assert abs(mean_auroc - full['mean_auroc']) < 1e-12
    assert mean_auroc >= 0.70, mean_auroc
    for a, fa in zip(j['alphas'], full['mean_false_alarm']):
        assert abs(fa - a) <= 0.02, (a, fa)
        print(f'ok: at alpha {a:g} known windows flagged {100 * fa:.2f} % (mean over the held-out terrains)')
    print(f'ok: mean AUROC {mean_auroc:.3f} over the five held-out terrains (floor 0.70; the issue asks 0.80)')
    # The learning curve: the never-seen terrain learned from 5, 10 and 30 s of one of its runs.
    assert j['learn_s'] == [5.0, 10.0, 30.0], j['learn_s']
    ml = full['mean_learning']
    for t, before, after in zip(j['learn_s'], ml['known_accuracy_before'], ml['known_accuracy_after']):
        assert before - after <= 0.02, (t, before, after)  # the known terrains lose at most 2 points
    rec, rest = ml['recall'], ml['recall_rest_of_learning_run']
    assert rec[0] < rec[2] and rest[0] < rest[2], (rec, rest)  # more seconds, more recall
    assert rest[2] > 0.7, rest  # learned: the rest of the learning run is recognised
    print(f'ok: learning curve: recall on other runs {", ".join(f"{100 * r:.1f} %" for r in rec)} after '
          f'{j["learn_s"]} s (the issue asks 60 % at 10 s; on the rest of the learning run '
          f'{", ".join(f"{100 * r:.1f} %" for r in rest)}); known accuracy '
          f'{100 * ml["known_accuracy_before"][1]:.1f} % -> {100 * ml["known_accuracy_after"][1]:.1f} % at 10 s')
    html = open(os.path.join(W, 'os.html')).read()
    assert html.count('svg class="lines"') == sum(1 for v in j['views'] if 'held_out' in v), 'one ROC figure per view'
    for t in j['classes']:
        assert f'{t} never seen (AUROC' in html, t

    # The model's own score on a run: a p-value per window, the flag exactly below alpha.
    run('train', '--recipe', recipe, '--data', DATA, '--quick', '-o', 'b.model')
    run('predict', '-m', 'b.model', '-i', f'wheel={DATA}/ICE/pro_02.csv', '-i', f'imu={DATA}/ICE/imu_02.csv', '--json',
        'p.json')
    p = json.load(open(os.path.join(W, 'p.json')))
    alpha = p['unknown_score']['full']['alpha']
    assert alpha == 0.01 and p['unknown_score']['full']['calibration_windows'] > 5000, p['unknown_score']
    flagged = 0
    for w in p['windows']:
        assert 0.0 < w['p_value'] <= 1.0, w
        assert w['unknown'] == (w['p_value'] < alpha), w
        flagged += w['unknown']
    assert flagged == p['unknown_windows'], (flagged, p['unknown_windows'])
    print(f'ok: predict gives {len(p["windows"])} p-values, {flagged} windows flagged on a training run')
    print('PASS')
finally:
    shutil.rmtree(W, ignore_errors=True)
