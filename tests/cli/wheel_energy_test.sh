#!/usr/bin/env bash
# The wheel-energy protocol end to end in CI's reduced mode (--quick: 2 model sessions, 1
# detector session, 1 test session, fewer windows): every study's table, the JSON, the HTML
# report (rendered in headless Chromium when available), stated floors, and the errors a user can
# cause. Run against the optimised build (CTest label "heavy").
# Usage: bash tests/cli/wheel_energy_test.sh <path-to-underfoot> [<repo-root>]
set -euo pipefail
[[ $# -ge 1 ]] || { echo "usage: $0 <path-to-underfoot> [<repo-root>]" >&2; exit 2; }
U=$(realpath "$1")
ROOT=$(realpath "${2:-$(dirname "$0")/../..}")
PY=/usr/bin/python3
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
cd "$W"
source "$ROOT/tests/cli/lib.sh"  # fail, check_rendered

echo "== evaluate --recipe wheel_energy --quick"
"$U" -q evaluate --recipe wheel_energy --quick --json result.json --html report.html > tables.txt
cat tables.txt
golden json wheel_energy_quick result.json
# Floors, well below what the quick protocol gives (docs/wheel_energy.md has the full protocol's
# figures), so that they fail on a real regression only.
"$PY" - result.json <<'PY'
import json, math, sys
j = json.load(open(sys.argv[1]))
assert j["surfaces"][4] == "artificial_grass" and j["unknown_surface"] == "artificial_grass", j["surfaces"]
fits = {f["surface"]: f for f in j["surface_models"]}
for name, f in fits.items():
    m = f["mape_percent"]
    # The DCT with the published orders (2 and 6) is the published model fitted another way.
    assert m["harmonic_published_basis"] < 25 and m["dct_3_largest"] < 25, (name, m)
# The five surfaces keep their order of effort: laminate < linoleums < carpet < grass.
a0 = {k: f["amplitude"][0] for k, f in fits.items()}
assert a0["laminate"] < a0["gray_linoleum"] < a0["needle_felt_carpet"] < a0["artificial_grass"], a0
c = j["classifier"]
rows = {(r["front_end"], r["experiment"]): r for r in c["experiments"]}
default = c["experiments"][0]["front_end"]
assert default == "friction-compensated K_e, Kalman-filtered", default
for exp in ("linear", "circle", "square"):
    r = rows[(default, exp)]
    print(f"  {exp}: {r['accuracy_no_memory']:.1f} % -> {r['accuracy_memory']:.1f} % with memory")
    assert r["accuracy_no_memory"] > 60 and r["accuracy_memory"] > 60, r
    assert r["scored_frames"] > 5000, r
assert rows[(default, "circle")]["undefined_frames"] > 0 and rows[(default, "linear")]["undefined_frames"] == 0
# The friction compensation is what lifts the linear runs (laminate vs the linoleums at other speeds).
pub = rows[("published K_e, Kalman-filtered", "linear")]
assert rows[(default, "linear")]["accuracy_no_memory"] > pub["accuracy_no_memory"] + 2, (rows[(default, "linear")], pub)
conf = c["linear_confusion_memory"]
assert len(conf) == 4 and sum(map(sum, conf)) == rows[(default, "linear")]["scored_frames"], conf
d = {m["name"]: m for m in j["detectors"]["models"]}
best = d[j["detectors"]["best"]]
print(f"  best detector {best['name']}: held-out surface {best['accuracy_per_surface'][4]:.1f} %, F {best['f_score']:.1f}")
assert best["accuracy_per_surface"][4] > 85 and best["balanced_accuracy"] > 90 and best["f_score"] > 80, best
assert len(j["detectors"]["best_accuracy_by_direction"]) == 5 and all(len(x) == 72 for x in j["detectors"]["best_accuracy_by_direction"])
ident = j["identification"]
assert len(ident["direction_order_deg"]) >= 9, ident["direction_order_deg"]
for row in ident["unknown_surface"]:
    assert len(row["mape_by_directions_from_3"]) == 7 and all(0 < e < 20 for e in row["mape_by_directions_from_3"]), row
cls = {x["database"].split(" ")[2]: x for x in ident["classification"]}
assert cls["identified"]["accuracy_per_surface"][4] > 60, cls
assert cls["measured"]["accuracy_per_surface"][4] > 60, cls
PY
grep -q "unknown-surface detectors" tables.txt || fail "tables lack the detector comparison"
grep -q "published: 9 directions x 0.5 s" tables.txt || fail "tables lack the identification study"
[[ $(grep -c '<svg class="heatmap"' report.html) -eq 1 ]] || fail "report: expected 1 confusion heatmap"
[[ $(grep -c '<svg class="lines"' report.html) -eq 4 ]] || fail "report: expected K_e by direction, memory, detection by direction, MAPE curves"
check_rendered report.html \
    --expect-selector 'svg.heatmap rect' --min-count 16 --expect-selector 'svg.lines polyline' --min-count 14 \
    --expect-selector 'svg.bars rect' --min-count 6

DATA="$ROOT/../shared/data/borealtc_husky"
if [[ -d "$DATA" ]]; then
  echo "== evaluate --recipe wheel_energy --data borealtc_husky (the energy classifier on the real skid-steer robot)"
  "$U" -q evaluate --recipe wheel_energy --data "$DATA" --json boreal.json --html boreal.html > boreal.txt
  tail -3 boreal.txt
  "$PY" - boreal.json <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
assert j["runs"] == 71 and j["samples"] > 40000, (j["runs"], j["samples"])
# Grouped by run: weak but far above the majority class (docs/wheel_energy_borealtc.md: 53.6 / 62.1 %).
assert 0.40 < j["plain"]["accuracy"] < 0.75 and j["memory"]["accuracy"] > j["baseline_majority_accuracy"] + 0.2, (j["plain"], j["memory"])
PY
  grep -q '<svg class="heatmap"' boreal.html || fail "BorealTC report: no confusion heatmap"
else
  echo "SKIP BorealTC part: $DATA is missing (CI puts ../shared beside the clone)"
fi

echo "== errors name the problem"
if "$U" -q evaluate --recipe wheel_energy --model svm > /dev/null 2> err.txt; then fail "--model was accepted"; fi
grep -q "are for dataset recipes" err.txt || { cat err.txt; fail "--model: message"; }
if "$U" -q evaluate --recipe wheel_energy --data /nonexistent > /dev/null 2> err.txt; then fail "a missing --data folder was accepted"; fi
grep -q "nonexistent" err.txt || { cat err.txt; fail "--data: message"; }
echo "wheel_energy_test: OK"
