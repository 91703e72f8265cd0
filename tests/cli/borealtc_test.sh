#!/usr/bin/env bash
# The recipe pipeline on the real BorealTC recordings (../shared/data/borealtc_husky), in CI's
# reduced mode (--quick: 20 trees, one repetition), with stated accuracy floors; plus the error
# messages for a broken recipe and a damaged data file.
# Usage: bash tests/cli/borealtc_test.sh <path-to-underfoot> <repo-root>
set -euo pipefail
[[ $# -ge 2 ]] || { echo "usage: $0 <path-to-underfoot> <repo-root>" >&2; exit 2; }
U=$(realpath "$1")
ROOT=$(realpath "$2")
DATA="$ROOT/../shared/data/borealtc_husky"
PY=/usr/bin/python3
if [[ ! -d $DATA ]]; then
  echo "SKIP: $DATA is missing (CI puts ../shared beside the clone)"
  exit 77
fi
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
cd "$W"
source "$ROOT/tests/cli/lib.sh"  # fail, golden

echo "== evaluate --quick on BorealTC"
"$U" -q evaluate --recipe "$ROOT/recipes/borealtc.toml" --data "$DATA" --quick --json result.json --html report.html \
  --export-windows windows.csv > tables.txt
cat tables.txt
golden json borealtc_quick result.json "$DATA=<data>" "$(realpath "$DATA")=<data>"
# Floors: the quick mode sits ~1 point under the full model; these fail on a real regression, not on noise.
"$PY" - result.json <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
v = j["views"]
floors = {("full", "a"): 0.94, ("full", "b"): 0.76, ("required", "a"): 0.90, ("required", "b"): 0.62}
bad = []
for (view, p), floor in floors.items():
    acc = v[view]["protocols"][p]["accuracy"]
    print(f"  {view} ({p}): {100*acc:.2f} % (floor {100*floor:.0f} %)")
    if acc < floor:
        bad.append(f"{view} ({p}) {acc:.4f} < {floor}")
assert len(v["full"]["runs"]) == 42, v["full"]["runs"]
assert len(v["required"]["runs"]) == 71, len(v["required"]["runs"])
assert v["full"]["windows"] == 10373 and v["required"]["windows"] == 48266, (v["full"]["windows"], v["required"]["windows"])
for view in ("full", "required"):
    assert v[view]["protocols"]["b"]["runs_in_train_and_test"] == 0, "grouped folds put a run in train and test"
    assert v[view]["protocols"]["a"]["runs_in_train_and_test"] > 0
m = j["mixed"]
assert m["done"] and m["view"] == "required" and m["labelled_windows"] > 4000, m
print(f"  (c) mixed run: {100*m['accuracy_smoothed']:.1f} % smoothed (floor 50 %), median delay {m['median_delay_s']:.2f} s")
if m["accuracy_smoothed"] < 0.50:
    bad.append(f"mixed {m['accuracy_smoothed']:.3f} < 0.50")
if bad:
    sys.exit("accuracy below the floor: " + "; ".join(bad))
PY
grep -q "grouped by run" tables.txt || fail "tables lack protocol (b)"
[[ $(grep -c '<svg class="heatmap"' report.html) -eq 4 ]] || fail "report: expected 4 confusion heatmaps"
grep -q '<svg class="timeline"' report.html || fail "report: no mixed-run timeline"
grep -q '<svg class="bars"' report.html || fail "report: no bar charts"
if [[ -x /usr/bin/chromium ]] && "$PY" -c 'import websocket, PIL' 2>/dev/null; then
  # The report as people see it: no console errors, no network, a non-blank page, every figure.
  "$PY" "$ROOT/tools/check_report.py" report.html --screenshot report.png \
    --expect-selector 'svg.heatmap rect' --min-count 100 --expect-selector 'svg.timeline rect' --min-count 20 \
    --expect-selector 'svg.bars rect' --min-count 40
else
  echo "  (Chromium check skipped: chromium or python3-websocket/python3-pil missing)"
fi
[[ $(wc -l < windows.csv) -eq 48267 ]] || fail "exported windows: expected 48266 rows + header"
head -1 windows.csv | grep -q '^run,label,partition,start_s,end_s,all_streams,fold_a_full' || fail "export header"

echo "== a second dataset of another layout (HapMat: class in the file name, other columns and rate)"
DATA2="$ROOT/../shared/data/hapmat_imu_texture"
if [[ -d $DATA2 ]]; then
  "$U" -q evaluate --recipe "$ROOT/recipes/hapmat.toml" --data "$DATA2" --json hapmat.json --html hapmat.html > hapmat.txt
  golden json hapmat_recipe hapmat.json "$DATA2=<data>" "$(realpath "$DATA2")=<data>"
  "$PY" - hapmat.json <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
v = j["views"]["full"]
assert len(v["runs"]) == 5 and v["windows"] == 1020, (v["runs"], v["windows"])
assert list(v["protocols"]) == ["a"], "hapmat runs protocol (a) only"
acc = v["protocols"]["a"]["accuracy"]
print(f"  hapmat (a): {100*acc:.2f} % over 3 repetitions (floor 90 %; chance 20 %)")
assert acc >= 0.90, acc
PY
  sed 's/^protocols = \["a"\].*/protocols = ["a", "b"]/' "$ROOT/recipes/hapmat.toml" > hapmat_b.toml
  if "$U" -q evaluate --recipe hapmat_b.toml --data "$DATA2" --json '' --html '' > out.txt 2> err.txt; then fail "an edited sealed recipe was accepted"; fi
  grep -q "hapmat_b.toml: .* since it was sealed" err.txt || { cat err.txt; fail "edited sealed recipe message"; }
  "$U" -q seal hapmat_b.toml
  if "$U" -q evaluate --recipe hapmat_b.toml --data "$DATA2" --json '' --html '' > out.txt 2> err.txt; then fail "protocol (b) with one run per class was accepted"; fi
  grep -q "protocol (b) needs at least 2 runs of every class, Fabric has 1" err.txt || { cat err.txt; fail "protocol (b) message"; }
else
  echo "  (skipped: $DATA2 is missing)"
fi

echo "== errors name the place"
# an unsealed hand-edited copy: without the seal line and the sealed key
sed '1d; /^sealed = true/d; s/^hop_s = 0.1/hop_s = 0.1\nhopp_s = 2/' "$ROOT/recipes/borealtc.toml" > bad.toml
if "$U" -q evaluate --recipe bad.toml --data "$DATA" > out.txt 2> err.txt; then fail "a recipe with an unknown key was accepted"; fi
grep -q "bad.toml:[0-9]*: windows.hopp_s: unknown key" err.txt || { cat err.txt; fail "unknown key message"; }
mkdir -p data/ASPHALT data/FLOORING data/ICE data/SANDY_LOAM data/SNOW
for c in ASPHALT FLOORING ICE SANDY_LOAM SNOW; do cp "$DATA/$c/pro_00.csv" data/$c/; done
sed -i '5s/^\([^,]*\),[^,]*/\1,oops/' data/ICE/pro_00.csv
if "$U" -q evaluate --recipe "$ROOT/recipes/borealtc.toml" --data data --quick > out.txt 2> err.txt; then fail "a damaged CSV was accepted"; fi
grep -q "ICE/pro_00.csv:5: column curL: \"oops\" is not a number" err.txt || { cat err.txt; fail "bad cell message"; }
if "$U" -q evaluate --recipe "$ROOT/recipes/borealtc.toml" --data nowhere > out.txt 2> err.txt; then fail "a missing data folder was accepted"; fi
grep -q "nowhere: not a directory (--data)" err.txt || { cat err.txt; fail "missing data message"; }
echo "PASS"
