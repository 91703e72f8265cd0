#!/usr/bin/env bash
# Strides and contacts ([segments], docs/recipes.md) through the whole recipe path: a simulated
# foot-force walk laid out as a dataset (a folder per surface, a file per walk), evaluated, trained,
# predicted and streamed with a strides recipe and a contacts recipe; prediction and the live
# recognizer give the same segments and numbers; a recipe mixing [segments] and [windows] is refused.
set -euo pipefail
U="$1"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
py=/usr/bin/python3

"$U" -q simulate foot_force -o walks.csv --seed 5 --train-strides 24 --test-strides 16 >/dev/null
# label and trial columns -> <label>/walk<trial>.csv with time_s,left,right
awk -F, 'NR > 1 { f = $4 "/walk" $5 ".csv"; if (!(f in seen)) { seen[f] = 1; system("mkdir -p " $4); print "time_s,left,right" > f }
                  print $1 "," $2 "," $3 > f }' walks.csv
[[ $(ls -d */ | wc -l) -eq 5 ]] || { echo "expected 5 surface folders" >&2; exit 1; }

segments_recipe() {  # $1 = the [segments] table
  cat <<TOML
recipe_version = 1
name = "walks"
[dataset]
label = "folder"
classes = ["hard_smooth_wood", "soft_rough_carpet", "soft_rough_foam", "soft_smooth_foam", "soft_smooth_thin_carpet"]
[streams.feet]
file = "walk{run}.csv"
time_column = "time_s"
channels = ["left", "right"]
rate_hz = 20
[clock]
rate_hz = 20
$1
[[features]]
channels = ["left", "right"]
stats = ["mean", "std", "rms", "wl", "min", "max"]
[model]
type = "knn"
k = 5
[evaluation]
folds = 2
partition_s = 40.0
TOML
}
# Strides with the foot-force method's descriptor curves inside each stride (N = 38 samples, d = 20).
segments_recipe '[[features]]
channels = ["left", "right"]
curves = ["rms", "mav", "var", "wl"]
window_s = 1.9
points = 20
[segments]
type = "strides"
channel = "left"
on = 150
off = 80
min_s = 2.0
max_s = 7.6' > strides.toml
segments_recipe '[segments]
type = "contacts"
channel = "right"
on = 150
off = 80
min_s = 0.5
max_s = 5.0
margin_s = 0.25' > contacts.toml

for kind in strides contacts; do
  "$U" -q evaluate --recipe $kind.toml --data . --json $kind.json --html $kind.html > $kind.txt
  $py - "$kind" <<'PY'
import json, sys
kind = sys.argv[1]
j = json.load(open(f"{kind}.json"))
assert j["segments"] == kind, j["segments"]
full = j["views"]["full"]
# 5 surfaces x 2 walks; every walk holds steady strides (contacts) enough to classify.
assert full["windows"] >= 100, full["windows"]
b = full["protocols"]["b"]["accuracy"]  # grouped by run: train on one walk, test on the other
assert b > 0.6, f"{kind}: grouped-by-run accuracy {b} (chance is 0.2)"
d = j["segments_dropped"]
assert set(d) == {"across_partitions", "warmup", "too_short", "too_long", "truncated"}, d
if kind == "strides":
    assert d["warmup"] >= 10, d  # at least the 2 warm-up strides of each of the 10 walks
print(f"{kind}: {full['windows']} segments, grouped by run {100 * b:.1f} %, partitions "
      f"{100 * full['protocols']['a']['accuracy']:.1f} %")
PY
  grep -q "$kind dropped over gaps or invalid values" $kind.txt
  "$U" -q train --recipe $kind.toml --data . -o $kind.model >/dev/null
  "$U" -q predict -m $kind.model -i soft_rough_foam --run 1 --json $kind.pred.json >/dev/null
  "$U" stream -m $kind.model -i feet=soft_rough_foam/walk1.csv > $kind.live.jsonl 2>/dev/null
  $py - "$kind" <<'PY'
import json, sys
kind = sys.argv[1]
batch = json.load(open(f"{kind}.pred.json"))["windows"]
live = [json.loads(l) for l in open(f"{kind}.live.jsonl") if l.startswith('{"window"')]
assert len(batch) >= 5 and len(batch) == len(live), (len(batch), len(live))
for a, b in zip(batch, live):
    assert a["window"] == b["window"] and a["start_s"] == b["start_s"] and a["end_s"] == b["time_s"], (a, b)
    assert a["probabilities"] == b["probabilities"], (a, b)
print(f"{kind}: predict and stream give the same {len(batch)} segments")
PY
done

# [windows] beside strides is refused, naming the file, the line and the key.
{ cat strides.toml; printf '[windows]\nlength_s = 1.0\nhop_s = 0.5\n'; } > both.toml
if "$U" -q evaluate --recipe both.toml --data . --json both.json 2> both.err; then
  echo "a recipe with [segments] strides and [windows] was accepted" >&2; exit 1
fi
grep -q 'both.toml:[0-9]*: windows: is for fixed windows; segments.type = "strides"' both.err || { cat both.err >&2; exit 1; }
echo "segments: ok"
