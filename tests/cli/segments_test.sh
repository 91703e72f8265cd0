#!/usr/bin/env bash
# Strides and contacts ([segments], docs/recipes.md) through the whole recipe path: a simulated
# foot-force walk written as a dataset (`simulate foot_force --dataset`: a folder per surface, a file
# per walk), evaluated, trained, predicted and streamed with a strides recipe and a contacts recipe;
# prediction and the live recognizer give the same segments and numbers; the shipped preset
# foot_force_strides evaluated, trained, predicted and exported; a recipe mixing [segments] and
# [windows] is refused.
set -euo pipefail
U="$1"
ROOT="$(cd "$2" && pwd)"
PY=/usr/bin/python3
py=$PY
source "$ROOT/tests/cli/lib.sh"  # golden
work=$(mktemp -d)
W="$work"
trap 'rm -rf "$work"' EXIT
cd "$work"

# The simulator as a data source: the walks in the recipe layout, a folder per surface and a file
# per walk (walk_00.csv: the training walk, walk_01.csv: the test walk).
"$U" -q simulate foot_force --dataset . --seed 5 --train-strides 24 --test-strides 16 >/dev/null
[[ $(ls -d */ | wc -l) -eq 5 ]] || { echo "expected 5 surface folders" >&2; exit 1; }
[[ $(head -1 soft_rough_foam/walk_01.csv) == "time_s,left,right" ]] || { echo "bad walk header" >&2; exit 1; }
if "$U" -q simulate impact_pad --dataset pad 2> pad.err; then echo "impact_pad --dataset was accepted" >&2; exit 1; fi
grep -q "only foot_force writes a dataset layout" pad.err || { cat pad.err >&2; exit 1; }

segments_recipe() {  # $1 = the [segments] table
  cat <<TOML
recipe_version = 1
name = "walks"
[dataset]
label = "folder"
classes = ["hard_smooth_wood", "soft_rough_carpet", "soft_rough_foam", "soft_smooth_foam", "soft_smooth_thin_carpet"]
[streams.feet]
file = "walk_{run}.csv"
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
  "$U" -q predict -m $kind.model -i soft_rough_foam --run 01 --json $kind.pred.json >/dev/null
  "$U" stream -m $kind.model -i feet=soft_rough_foam/walk_01.csv > $kind.live.jsonl 2>/dev/null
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

# The shipped preset, recipes/foot_force_strides.toml (the foot-force method as a dataset recipe):
# evaluated, trained, predicted, and exported for the microcontroller.
"$U" -q evaluate --recipe foot_force_strides --data . --json preset.json --html "" > preset.txt
$py - <<'PY'
import json
j = json.load(open("preset.json"))
assert j["segments"] == "strides" and j["recipe"]["name"] == "foot_force_strides", (j["segments"], j["recipe"])
full = j["views"]["full"]
assert full["features"] == 160, full["features"]  # 2 feet x 4 descriptors x 20 points
b = full["protocols"]["b"]["accuracy"]
assert b > 0.6, f"preset: grouped-by-walk accuracy {b} (chance is 0.2)"
print(f"foot_force_strides: {full['windows']} strides, grouped by walk {100 * b:.1f} %")
PY
golden json foot_force_strides_walks preset.json
"$U" -q train --recipe foot_force_strides --data . -o preset.model >/dev/null
"$U" -q predict -m preset.model -i hard_smooth_wood --run 01 --json preset.pred.json >/dev/null
"$U" -q export -m preset.model --target cortex-m4 -o preset_model.hpp >/dev/null
grep -q "\.curves = {kCurves, 4}" preset_model.hpp || { echo "the exported header has no curve block" >&2; exit 1; }
# The preset's kNN keeps float32 rows (precision = "float"): the header holds them as floats.
grep -q "inline constexpr float kKnnRows0_0\[kRows0_0 \* kGroupDim0_0\]" preset_model.hpp ||
  { echo "the preset's exported kNN rows are not float32" >&2; exit 1; }

# The method's fused vote (model type knn_vote: one kNN per descriptor, fused by the method's rule)
# on the same preset: evaluated, trained, predicted and exported the same (scripts/mcu_check.sh
# runs its firmware under qemu against the host).
"$U" -q evaluate --recipe foot_force_strides --data . --model knn_vote --json vote.json --html "" > vote.txt
grep -q "kNN vote (one kNN per descriptor, fused as the foot-force method), k = 3" vote.txt || { cat vote.txt >&2; exit 1; }
$py - <<'PY'
import json
j = json.load(open("vote.json"))
b = j["views"]["full"]["protocols"]["b"]["accuracy"]
assert b > 0.5, f"fused vote: grouped-by-walk accuracy {b} (chance is 0.2)"
print(f"foot_force_strides, fused vote: grouped by walk {100 * b:.1f} %")
PY
"$U" -q train --recipe foot_force_strides --data . --model knn_vote -o vote.model >/dev/null
$py - <<'PY'
import json
text = open("vote.model").read()
payload = json.loads(text[text.index("\n") + 1:])
groups = payload["views"][0]["classifier"]["params"]["groups"]
# 2 feet x 4 descriptors x 20 points; one group per descriptor, both feet in it.
assert len(groups) == 160 and sorted(set(groups)) == [0, 1, 2, 3], groups[:45]
assert groups[:20] == [0] * 20 and groups[80:100] == [0] * 20, "left.rms and right.rms are one group"
PY
"$U" -q predict -m vote.model -i hard_smooth_wood --run 01 --json vote.pred.json >/dev/null
"$U" -q export -m vote.model --target cortex-m4 -o vote.hpp >/dev/null
grep -q "inline constexpr std::size_t kGroups0 = 4;" vote.hpp || { echo "the exported vote has not 4 groups" >&2; exit 1; }
grep -q "uf::models::FuseDescriptorVotes<double>" vote.hpp || { echo "the exported vote does not fuse" >&2; exit 1; }

# [windows] beside strides is refused, naming the file, the line and the key.
{ cat strides.toml; printf '[windows]\nlength_s = 1.0\nhop_s = 0.5\n'; } > both.toml
if "$U" -q evaluate --recipe both.toml --data . --json both.json 2> both.err; then
  echo "a recipe with [segments] strides and [windows] was accepted" >&2; exit 1
fi
grep -q 'both.toml:[0-9]*: windows: is for fixed windows; segments.type = "strides"' both.err || { cat both.err >&2; exit 1; }
echo "segments: ok"
