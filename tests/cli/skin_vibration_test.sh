#!/usr/bin/env bash
# The skin-vibration protocol end to end in CI's reduced mode (--quick: 2 split repeats, 5-fold x 2
# CV, hardness 5-fold x 4): every study's table, the JSON, the HTML report (rendered in headless
# Chromium when available), floors well below the measured figures (docs/skin_vibration.md), the
# HapMat study on the real recordings when ../shared/data is beside the clone, and the errors a
# user can cause. Run against the optimised build (CTest label "heavy").
# Usage: bash tests/cli/skin_vibration_test.sh <path-to-underfoot> [<repo-root>]
set -euo pipefail
[[ $# -ge 1 ]] || { echo "usage: $0 <path-to-underfoot> [<repo-root>]" >&2; exit 2; }
U=$(realpath "$1")
ROOT=$(realpath "${2:-$(dirname "$0")/../..}")
PY=/usr/bin/python3
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
cd "$W"
source "$ROOT/tests/cli/lib.sh"  # fail, check_rendered

echo "== evaluate --recipe skin_vibration --quick"
"$U" -q evaluate --recipe skin_vibration --quick --json result.json --html report.html > tables.txt
head -16 tables.txt
golden json skin_vibration_quick result.json
"$PY" - result.json <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
assert j["textures"] == ["sand_paper", "glass", "sponge", "paper", "bubble_plastic"], j["textures"]
t = {r["descriptor"]: r for r in j["texture"]}
assert len(t) == 11, list(t)
for name, r in t.items():
    conf = r["confusion"]
    # 2 repeats x 45 test records, every one in the confusion matrix.
    assert len(conf) == 5 and sum(map(sum, conf)) == 90, (name, conf)
    assert 0.2 <= r["mean_confidence"] <= 1.0, r
best = max(t.values(), key=lambda r: r["accuracy_mean"])
print(f"  texture: best {best['descriptor']} {best['accuracy_mean']:.1f} %, mobility {t['mobility']['accuracy_mean']:.1f} %")
assert best["accuracy_mean"] > 75 and t["mobility"]["accuracy_mean"] > 55, best
w = {r["descriptor"]: r for r in j["weight"]}
print(f"  weight, mobility+correlation: {w['mobility+correlation']['mean']:.1f} %")
assert w["mobility+correlation"]["mean"] > 75 and len(w["mobility+correlation"]["accuracy_per_texture"]) == 5
cats = [c for c in j["weight_categories"] if c["covariance"] == "diagonal" and c["texture"] != "all textures"]
assert len(cats) == 5
mean_cat = sum(c["accuracy"] for c in cats) / 5
print(f"  weight categories (diagonal): mean class-to-cluster {mean_cat:.1f} %")
assert mean_cat > 70, cats
kg = j["protocol"]["unseen_weights_kg"]
light, heavy = kg.index(0.3), kg.index(1.8)
# Fresh trials: the lightest weight lands mostly in the light category, the heaviest in the heavy one.
assert sum(c["heavy_share_of_unseen"][light] < 25 for c in cats) >= 4, cats
assert sum(c["heavy_share_of_unseen"][heavy] > 60 for c in cats) >= 3, cats
h = j["hardness"]
print(f"  hardness: {h['accuracy_mean']:.1f} % (published 70)")
assert 45 < h["accuracy_mean"] < 90 and sum(map(sum, h["confusion"])) == 150 * h["repeats"], h
assert h["confusion"][2][2] > 0.75 * sum(h["confusion"][2]), "sponge (the softest) must be recognised by force"
p = {(x["a"], x["b"]): x for x in j["pairwise_clustering"]}
assert len(p) == 10 and p[("glass", "sponge")]["accuracy"] > 75, p[("glass", "sponge")]
# Never-seen texture (docs/open_set.md): each texture held out in turn. 96 calibration records per
# fold: the smallest p-value is 1/97, so alpha = 1 % can flag nothing (the report says so); at 5 %
# known records are flagged at most 2 points above alpha (quick mode: 2.7 %, conservative: the fold
# models that calibrate saw fewer records than the model they calibrate), and every texture scores
# above chance.
o = j["open_set"]["views"][0]
assert len(o["held_out"]) == 5 and o["runs"] == 150, o["runs"]
assert all(h["smallest_p_value"] > 0.01 for h in o["held_out"]) and o["mean_flagged"][0] == 0.0, o
assert o["mean_false_alarm"][1] <= 0.05 + 0.02, o["mean_false_alarm"]
assert o["mean_auroc"] >= 0.75 and all(h["auroc"] > 0.6 for h in o["held_out"]), [h["auroc"] for h in o["held_out"]]
print(f"  open set: mean AUROC {o['mean_auroc']:.3f}, false alarms at 5 %: {o['mean_false_alarm'][1]:.3f}")
PY
grep -q "at alpha = 1 % nothing can be flagged" tables.txt || fail "tables lack the open set's note on the smallest p-value"
grep -q "hardness: SVM on the grip's total normal force" tables.txt || fail "tables lack the hardness study"
grep -q "pairwise clustering" tables.txt || fail "tables lack the pairwise clustering"
[[ $(grep -c '<svg class="heatmap"' report.html) -eq 4 ]] || fail "report: expected 4 confusion heatmaps (3 texture, hardness)"
grep -q '<svg class="lines"' report.html || fail "report: no fresh-trial weight curve"
check_rendered report.html \
    --expect-selector 'svg.heatmap rect' --min-count 100 --expect-selector 'svg.lines polyline' --min-count 5 \
    --expect-selector 'svg.bars rect' --min-count 11

DATA="$ROOT/../shared/data/hapmat_imu_texture"
if [[ -d "$DATA" ]]; then
  echo "== evaluate --recipe skin_vibration --data hapmat_imu_texture (real swipes, contiguous time blocks)"
  "$U" -q evaluate --recipe skin_vibration --data "$DATA" --json hapmat.json --html hapmat.html > hapmat.txt
  tail -9 hapmat.txt
  golden json skin_vibration_hapmat hapmat.json "$DATA=<data>" "$(realpath "$DATA")=<data>"
  "$PY" - hapmat.json <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
assert j["materials"] == ["Fabric", "Leather", "Metal", "Paper", "Wood"] and j["windows_per_material"] == 60, j
assert abs(j["rate_hz"] - 100) < 1e-6 and len(j["rows"]) == 22
r = {(x["sensors"], x["descriptor"]): x for x in j["rows"]}
# docs/skin_vibration.md: 94.0 % with accel+gyro activity+mobility, 78.0 % accel mobility.
assert r[("accel+gyro", "activity+mobility")]["block_accuracy"] > 85, r[("accel+gyro", "activity+mobility")]
assert r[("accel", "mobility")]["block_accuracy"] > 65, r[("accel", "mobility")]
assert sum(map(sum, j["best_confusion"])) == 300
PY
  grep -q '<svg class="heatmap"' hapmat.html || fail "HapMat report: no confusion heatmap"
  echo "== a damaged HapMat copy is refused naming file:line:column"
  mkdir bad && cp "$DATA"/*.csv bad/ && chmod u+w bad/*.csv
  sed -i '101s/^\([^,]*\),[^,]*,/\1,nan,/' bad/Metal_1.csv
  if "$U" -q evaluate --recipe skin_vibration --data bad > /dev/null 2> err.txt; then fail "a NaN was accepted"; fi
  grep -q "Metal_1.csv:101:" err.txt && grep -q "not finite" err.txt || { cat err.txt; fail "NaN: message"; }
  cp "$DATA"/Metal_1.csv bad/ && chmod u+w bad/Metal_1.csv && sed -i '3000d' bad/Metal_1.csv
  if "$U" -q evaluate --recipe skin_vibration --data bad > /dev/null 2> err.txt; then fail "a gap was accepted"; fi
  grep -q "Metal_1.csv:3000:1: a gap" err.txt || { cat err.txt; fail "gap: message"; }
else
  echo "SKIP HapMat part: $DATA is missing (CI puts ../shared beside the clone)"
fi

echo "== the method recipe: study blocks a recipe selects, an edited copy, --set"
# The shipped recipe by name and as a file give the same numbers; a copy whose study.blocks keeps
# only the texture block runs that block alone, with the same texture figures; --set narrows too.
"$U" -q evaluate --recipe skin_vibration --quick --study texture,hardness --json sub.json --html sub.html > sub.txt
grep -q "^texture: RBF SVM" sub.txt && grep -q "^hardness: SVM" sub.txt || fail "--study texture,hardness: tables"
if grep -q "^weight: binary SVM\|^pairwise clustering" sub.txt; then fail "--study ran a block it was not given"; fi
[[ $(grep -c '<h2>' sub.html) -eq 2 ]] || fail "--study texture,hardness: expected 2 report sections"
"$U" recipes --show skin_vibration | sed 's/^blocks = .*/blocks = ["texture"]/' > mine.toml
"$U" -q evaluate --recipe mine.toml --quick --json mine.json --html '' > /dev/null
"$PY" - result.json sub.json mine.json <<'PY'
import json, sys
full, sub, mine = (json.load(open(p)) for p in sys.argv[1:])
assert sub["texture"] == full["texture"] and mine["texture"] == full["texture"], "texture block differs when run alone"
assert sub["hardness"] == full["hardness"], "hardness block differs when run alone"
assert mine["weight"] == [] and mine["pairwise_clustering"] == [] and mine["weight_categories"] == [], "blocks outside study.blocks ran"
assert mine["hardness"] is None, "the hardness block ran outside study.blocks"
PY
if "$U" -q evaluate --recipe mine.toml --set study.cv_folds=1 > /dev/null 2> err.txt; then fail "--set cv_folds=1 was accepted"; fi
grep -q -- "--set:1: study.cv_folds: 1 is out of range \[2, 100\]" err.txt || { cat err.txt; fail "--set: message"; }
sed 's/^cv_folds = 10/cv_fold = 10/' mine.toml > typo.toml
if "$U" -q evaluate --recipe typo.toml > /dev/null 2> err.txt; then fail "an unknown key was accepted"; fi
grep -q "typo.toml:[0-9]*: study.cv_fold: unknown key" err.txt || { cat err.txt; fail "unknown key: message"; }

echo "== errors name the problem"
if "$U" -q evaluate --recipe skin_vibration --model svm > /dev/null 2> err.txt; then fail "--model was accepted"; fi
grep -q "are for dataset recipes" err.txt || { cat err.txt; fail "--model: message"; }
if "$U" -q evaluate --recipe skin_vibration --data /nonexistent > /dev/null 2> err.txt; then fail "a missing --data folder was accepted"; fi
grep -q "/nonexistent: not a directory" err.txt || { cat err.txt; fail "--data: message"; }
echo "skin_vibration_test: OK"
