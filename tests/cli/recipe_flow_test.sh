#!/usr/bin/env bash
# The README's flow from recordings to the robot on BorealTC (issue 21): train --recipe (quick),
# predict on the MIXED run (JSON, CSV, the HTML timeline rendered in headless Chromium), stream
# the MIXED run's file and a run with the IMU live, equal to predict number for number; and the
# refusals: a damaged model file, a model of another kind, unknown or missing streams, an output
# that is an input. (`evaluate --quick` on the same recipe is tests/cli/borealtc_test.sh.)
# Usage: bash tests/cli/recipe_flow_test.sh <path-to-underfoot> <repo-root>
set -euo pipefail
[[ $# -ge 2 ]] || { echo "usage: $0 <path-to-underfoot> <repo-root>" >&2; exit 2; }
U=$(realpath "$1")
ROOT=$(realpath "$2")
D="$ROOT/../shared/data/borealtc_husky"
PY=/usr/bin/python3
[[ -d $D ]] || { echo "SKIP: $D is missing (CI puts ../shared beside the clone)"; exit 77; }
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
cd "$W"
fail() { echo "FAIL: $*" >&2; exit 1; }
ok() { echo "   ok: $*"; }

echo "== --version"
v=$("$U" --version)
[[ $v =~ ^underfoot\ [0-9]+\.[0-9]+\.[0-9]+$ ]] || fail "--version printed '$v'"
ok "$v"

echo "== train --recipe (quick: 20 trees)"
"$U" -q train --recipe "$ROOT/recipes/borealtc.toml" --data "$D" -o m.model --quick >train.out
cat train.out
grep -q "full view (wheel + imu): 138 features, 10373 training windows from 42 runs" train.out || fail "full view not as expected"
grep -q "required view (wheel): 38 features, 48266 training windows from 71 runs" train.out || fail "required view not as expected"
head -c 40 m.model | grep -q "^UNDERFOOT-MODEL 1 recipe_model " || fail "not a recipe_model file"

echo "== predict on MIXED"
"$U" predict -m m.model -i "$D/MIXED" --json p.json --csv p.csv --html p.html >predict.out
cat predict.out
"$PY" - p.json p.csv <<'EOF'
import csv, json, sys
j = json.load(open(sys.argv[1]))
assert j["run"] == "MIXED/00" and j["streams"] == "wheel", (j["run"], j["streams"])
assert j["labelled_windows"] == 4694, j["labelled_windows"]
assert j["view_windows"] == {"full": 0, "required": len(j["windows"])}, j["view_windows"]
acc = j["accuracy"]
# The evaluation's protocol (c) on the same run gives 57.2 % at 100 trees; a floor, not a tuned value.
assert 0.50 <= acc <= 0.70, acc
rows = list(csv.DictReader(open(sys.argv[2])))
assert len(rows) == len(j["windows"])
for r, w in zip(rows, j["windows"]):
    assert r["label"] == w["label"] and float(r["end_s"]) == w["end_s"], (r, w)
    assert abs(sum(w["probabilities"].values()) - 1) < 1e-9
print(f"   ok: {len(rows)} windows, accuracy {100*acc:.2f} % on {j['labelled_windows']} labelled; CSV = JSON")
EOF
grep -c '<rect ' p.html >/dev/null || fail "no timeline in the report"
if [[ -x /usr/bin/chromium ]] && "$PY" -c 'import websocket, PIL' 2>/dev/null; then
  "$PY" "$ROOT/tools/check_report.py" p.html --screenshot p.png --expect-selector 'svg.timeline rect' --min-count 100 \
    --expect-selector 'svg.bars' --min-count 1 --timeout 120 || fail "the prediction report does not render cleanly"
  ok "the timeline report renders in headless Chromium"
else
  echo "   (Chromium or python3-websocket/python3-pil missing: the report is not rendered)"
fi

echo "== stream = predict, number for number"
cmp_stream() {  # predict.json stream.jsonl
  "$PY" - "$1" "$2" <<'EOF'
import json, sys
p = json.load(open(sys.argv[1]))["windows"]
s = [json.loads(l) for l in open(sys.argv[2]) if l.startswith('{"window"')]
assert len(p) == len(s), (len(p), len(s))
for a, b in zip(p, s):
    for ka, kb in (("window", "window"), ("end_s", "time_s"), ("start_s", "start_s"), ("view", "view"), ("label", "label"),
                   ("probabilities", "probabilities"), ("smoothed_label", "smoothed_label"), ("smoothed", "smoothed"),
                   ("p_value", "p_value"), ("unknown", "unknown")):
        assert a[ka] == b[kb], (a["window"], ka, a[ka], b[kb])
    assert 0 < a["p_value"] <= 1, a
print(f"   ok: {len(s)} windows identical (labels, probabilities, smoothing, unknown score, times, views)")
EOF
}
"$U" -q stream -m m.model --input "wheel=$D/MIXED/pro_00.csv" >s.jsonl
cmp_stream p.json s.jsonl
"$U" -q predict -m m.model -i "wheel=$D/ICE/pro_02.csv" -i "imu=$D/ICE/imu_02.csv" --json p2.json >/dev/null
"$U" -q stream -m m.model --input "wheel=$D/ICE/pro_02.csv" --input "imu=$D/ICE/imu_02.csv" --health h.json >s2.jsonl
cmp_stream p2.json s2.jsonl
"$PY" - h.json <<'EOF'
import json, sys
h = json.load(open(sys.argv[1]))
r = h["recognizer"]
assert r["kind"] == "recipe_model" and r["view_windows"]["full"] > 500, r
for i in h["inputs"]:
    assert i["bad_lines"] == 0 and i["header_lines"] == 1 and i["samples"] > 0, i
assert h["stop"] == "end of input", h["stop"]
print(f"   ok: health: {r['windows']} windows ({r['view_windows']}), every line a sample or the header")
EOF

echo "== refusals"
refuse() {  # expected-text command...
  local want=$1
  shift
  if "$@" >out.txt 2>err.txt; then fail "accepted: $*"; fi
  grep -qF -- "$want" err.txt || fail "'$*' did not say '$want': $(cat err.txt)"
  ok "refused: $(head -c 150 err.txt)"
}
cp m.model bad.model
printf 'X' | dd of=bad.model bs=1 seek=5000 conv=notrunc status=none
refuse "bad.model" "$U" predict -m bad.model -i "$D/MIXED"
refuse "bad.model" "$U" stream -m bad.model --input "wheel=$D/MIXED/pro_00.csv"
"$U" -q simulate foot_force -o walk.csv
"$U" -q train -i walk.csv -o ff.model >/dev/null
refuse "predict takes recipe models" "$U" predict -m ff.model -i "$D/MIXED"
refuse 'no stream "gps"' "$U" predict -m m.model -i "gps=$D/MIXED/pro_00.csv"
refuse "no file for the required stream wheel" "$U" predict -m m.model -i "imu=$D/ICE/imu_02.csv"
refuse "not a stream of the model's recipe" "$U" stream -m m.model --input "gps=$D/MIXED/pro_00.csv"
refuse "no input for the required stream wheel" "$U" stream -m m.model --input "imu=$D/ICE/imu_02.csv"
refuse "runs here" "$U" predict -m m.model -i "$D/ICE"
refuse "--json" "$U" predict -m m.model -i "$D/MIXED" --json m.model
refuse "check each stream's time_unit" "$U" train --recipe <(sed 's/^time_column = "time"/time_column = "time"\ntime_unit = "ms"/' "$ROOT/recipes/borealtc.toml" | grep -v '^# underfoot-checksum' | grep -v '^sealed') --data "$D" -o x.model --quick
echo "PASS: recipe_flow_test.sh"
