#!/usr/bin/env bash
# The impact-pad protocol end to end in CI's reduced mode (--quick: 10 impacts per run, 5
# repetitions, 2 for the sensor/corruption/PCA studies, 20 trees): every study, its tables, the
# JSON, the HTML report (in headless Chromium when available), stated floors; and the errors a
# user can cause. Run against the optimised build (CTest label "heavy").
# Usage: bash tests/cli/impact_pad_test.sh <path-to-underfoot> <repo-root>
set -euo pipefail
[[ $# -ge 2 ]] || { echo "usage: $0 <path-to-underfoot> <repo-root>" >&2; exit 2; }
U=$(realpath "$1")
ROOT=$(realpath "$2")
PY=/usr/bin/python3
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
cd "$W"
source "$ROOT/tests/cli/lib.sh"  # fail, check_rendered

echo "== evaluate --recipe impact_pad --quick"
"$U" -q evaluate --recipe impact_pad --quick --json result.json --html report.html --export-features features.csv > tables.txt
cat tables.txt
golden json impact_pad_quick result.json
# Floors. With 2000 impacts and 5 repetitions the seed noise of the forest is about 1.5 points
# (sd over repetitions), so these fail on a real regression only: the full protocol (docs/impact_pad.md)
# gives about 97 % for the forest.
"$PY" - result.json features.csv <<'PY'
import csv, json, sys
j = json.load(open(sys.argv[1]))
seg = j["segmentation"]
assert seg["true_contacts"] == 2000, seg
assert seg["impacts"] == 2000 and seg["matched_to_true_contacts"] == 2000, f"segmentation lost impacts: {seg}"
acc = {c["model"]: c["accuracy"]["mean"] for c in j["comparison"]}
print("  " + ", ".join(f"{k}: {v:.1f} %" for k, v in acc.items()))
assert acc["random forest"] >= 92.0, acc
assert acc["random forest + memory (exponential)"] >= acc["random forest"] - 1.0, acc
for model in ("kNN (k = 1)", "Gaussian naive Bayes", "RBF SVM (libsvm)"):
    assert acc[model] >= 60.0, (model, acc[model])
ch = j["changes"]
assert len(ch) == 17 and ch[0]["changes_per_1000"] == 10 and ch[11]["changes_per_1000"] == 500 and ch[-1]["changes_per_1000"] == 999, ch
# Memory helps on long stretches of one terrain and costs when the terrain changes at every step.
assert ch[-1]["memory"]["mean"] < ch[-1]["random_forest"]["mean"], ch[-1]
assert j["memory_crossover_changes_per_1000"] > 0, j["memory_crossover_changes_per_1000"]
# Never-seen terrain (docs/open_set.md): every terrain held out in turn; the calibration holds
# (false alarms within 2 points of alpha, mean over the held-out terrains) and the score finds
# unseen ground better than chance on each (quick mode: about 0.88 on average).
o = j["open_set"]["views"][0]
assert len(o["held_out"]) == 10, len(o["held_out"])
for a, fa in zip(j["open_set"]["alphas"], o["mean_false_alarm"]):
    assert abs(fa - a) <= 0.02, (a, fa)
assert o["mean_auroc"] >= 0.80 and all(h["auroc"] > 0.6 for h in o["held_out"]), [h["auroc"] for h in o["held_out"]]
print(f"  open set: mean AUROC {o['mean_auroc']:.3f}, false alarms {o['mean_false_alarm']} at {j['open_set']['alphas']}")
assert len(j["sensor_subsets"]) == 9 and j["sensor_subsets"][-1]["sensors"] == "all four"
for kind in ("white noise", "zeros", "both"):
    rows = j["corruption"][kind]
    assert len(rows) == 11 and rows[0]["corrupted_share"] == 0 and rows[-1]["corrupted_share"] == 1, rows
    assert rows[-1]["random_forest"]["mean"] < rows[0]["random_forest"]["mean"], (kind, rows)
assert 50 <= j["held_out_trial"]["random_forest"]["mean"] <= 100, j["held_out_trial"]
assert j["pca"]["dims"] == 18 and 0 < j["pca"]["explained_variance"] <= 1
assert len(j["features"]) == 81 and len(set(j["features"])) == 81
rows = list(csv.reader(open(sys.argv[2])))
assert rows[0][:7] == ["run", "terrain", "trial", "set", "impact", "group", "label"] and rows[0][7:] == j["features"], rows[0][:9]
assert len(rows) == 2001, len(rows)
PY
grep -q "memory stops paying\|memory pays at every" tables.txt || fail "tables lack the change-frequency result"
grep -q "PCA to 18 dimensions" tables.txt || fail "tables lack the PCA result"
grep -q "whole trials held out" tables.txt || fail "tables lack the held-out trial result"
[[ $(grep -c '<svg class="heatmap"' report.html) -eq 2 ]] || fail "report: expected 2 confusion heatmaps"
[[ $(grep -c '<svg class="lines"' report.html) -eq 4 ]] || fail "report: expected the change-frequency, gain, corruption and open-set ROC curves"
[[ $(grep -c '<svg class="bars"' report.html) -eq 3 ]] || fail "report: expected 3 bar charts (models, importances, sensors)"
check_rendered report.html \
    --expect-selector 'svg.heatmap rect' --min-count 200 --expect-selector 'svg.lines polyline' --min-count 6 \
    --expect-selector 'svg.bars rect' --min-count 30

echo "== errors name the problem"
if "$U" -q evaluate --recipe impact_pad --quick --study compare,bogus > /dev/null 2> err.txt; then fail "an unknown study was accepted"; fi
grep -q "unknown 'bogus'" err.txt || { cat err.txt; fail "unknown study: message"; }
if "$U" -q evaluate --recipe impact_pad --data /tmp > /dev/null 2> err.txt; then fail "--data was accepted"; fi
grep -q "takes no --data" err.txt || { cat err.txt; fail "--data: message"; }
if "$U" -q evaluate --recipe impact_pad --model svm > /dev/null 2> err.txt; then fail "--model was accepted"; fi
grep -q "are for dataset recipes" err.txt || { cat err.txt; fail "--model: message"; }
if "$U" -q evaluate --recipe impact_pad --features /nonexistent.csv > /dev/null 2> err.txt; then fail "a missing --features file was accepted"; fi
grep -q "nonexistent.csv: cannot open" err.txt || { cat err.txt; fail "--features: message"; }
# A damaged exported matrix: the cell is named by file:line:column and feature.
"$PY" -c "
import sys
l = open('features.csv').read().split('\n'); c = l[2].split(','); c[20] = 'nan'; l[2] = ','.join(c)
open('bad.csv', 'w').write('\n'.join(l))"
if "$U" -q evaluate --recipe impact_pad --features bad.csv --study compare > /dev/null 2> err.txt; then fail "a NaN feature was accepted"; fi
grep -q "bad.csv:3:21: tactile.heel2.kurt: 'nan' is not a finite number" err.txt || { cat err.txt; fail "NaN feature: message"; }
# The studies rerun on the exported matrix give the simulated run's comparison (same rows, same seeds).
"$U" -q evaluate --recipe impact_pad --quick --features features.csv --study compare --json again.json > /dev/null
"$PY" -c "
import json
a = json.load(open('result.json'))['comparison']; b = json.load(open('again.json'))['comparison']
assert [x['accuracy'] for x in a] == [x['accuracy'] for x in b], (a, b)"
echo "impact_pad_test: OK"
