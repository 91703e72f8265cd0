#!/usr/bin/env bash
# Issue 20, names and bounds of recipes, with the real CLI on a tiny dataset made here (runs
# everywhere, no ../shared needed): a class named "../evil" is refused naming the recipe line and
# nothing outside --data is read; a duplicate header column and a
# clock too large for the run's input are refused by name; names with commas, quotes and markup
# are quoted in the exported CSV and escaped in the HTML report.
# Usage: bash tests/cli/recipe_names_test.sh <path-to-underfoot>
set -euo pipefail
[[ $# -ge 1 ]] || { echo "usage: $0 <path-to-underfoot>" >&2; exit 2; }
U=$(realpath "$1")
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
cd "$W"
fail() { echo "FAIL: $*" >&2; exit 1; }

# One run file: 20 s at 10 Hz, a sine whose frequency depends on the class.
run_file() {  # <path> <frequency>
  awk -v f="$2" 'BEGIN { print "time,x"; for (i = 0; i <= 200; i++) { t = i / 10; printf "%.2f,%.6f\n", t, sin(6.2831853 * f * t) + 0.1 * (i % 3) } }' > "$1"
}
mkdir -p data/A data/B evil
for r in 01 02; do run_file "data/A/w_$r.csv" 0.5; run_file "data/B/w_$r.csv" 2; done
run_file evil/w_01.csv 1  # outside --data: must never be read

recipe() {  # <classes> [clock rate]
  cat <<TOML
recipe_version = 1
name = "tiny"
[dataset]
label = "folder"
classes = $1
[streams.w]
file = "w_{run}.csv"
time_column = "time"
channels = ["x"]
[clock]
rate_hz = ${2:-10}
[windows]
length_s = 1.0
hop_s = 0.5
[[features]]
channels = ["x"]
stats = ["mean", "std", "zcr"]
[model]
type = "gaussian_nb"
[evaluation]
folds = 2
partition_s = 5.0
protocols = ["a"]
TOML
}

expect_refusal() {  # <what> <expected text> <command...>
  local what=$1 text=$2
  shift 2
  if "$@" > out.txt 2>&1; then cat out.txt; fail "$what: accepted"; fi
  grep -qF -- "$text" out.txt || { cat out.txt; fail "$what: message lacks: $text"; }
  echo "  refused: $(grep -F -- "$text" out.txt | head -1)"
}

echo "== a class named \"../evil\" is refused naming the recipe line"
recipe '["A", "../evil"]' > evil.toml
expect_refusal "../evil" "evil.toml:5: dataset.classes[1]: class name '../evil' contains a path separator" \
  "$U" -q evaluate --recipe evil.toml --data data --json evil.json --html evil.html
[[ ! -e evil.json && ! -e evil.html ]] || fail "../evil: outputs were written"
recipe '["A", ".."]' > dots.toml
expect_refusal ".." "dots.toml:5: dataset.classes[1]: class name '..' contains '..'" \
  "$U" -q evaluate --recipe dots.toml --data data --json dots.json

echo "== a class folder that is a symbolic link (the owner's layout) is followed"
mkdir linked && cp -r data/A linked/A && ln -s "$(realpath data/B)" linked/B
recipe '["A", "B"]' > ab.toml
"$U" -q evaluate --recipe ab.toml --data linked --json linked.json --html '' >/dev/null 2>err.txt || fail "symlinked class folder refused: $(cat err.txt)"
[[ -s linked.json ]] || fail "symlink: no result written"

echo "== an output onto one of the run files in --data is refused before anything is read"
cp data/B/w_01.csv keep.csv
recipe '["A", "B"]' > ab2.toml
expect_refusal "output onto a run file" "--json 'data/B/w_01.csv' is the same file as the input --data (run B/01)" \
  "$U" -q evaluate --recipe ab2.toml --data data --json data/B/w_01.csv --html ''
cmp -s keep.csv data/B/w_01.csv || fail "the run file was changed"

echo "== a duplicate header column is refused with file:line:column"
mkdir -p dup/A dup/B && cp data/A/* dup/A && cp data/B/* dup/B
sed -i '1s/.*/time,x,x/; 2,$s/$/,0/' dup/A/w_01.csv
expect_refusal "duplicate column" "w_01.csv:1:8: column 'x' appears twice in the header (first at column 6)" \
  "$U" -q evaluate --recipe ab.toml --data dup --json dup.json

echo "== a clock too large for the run's input is refused naming clock.rate_hz"
recipe '["A", "B"]' 1e6 > fast.toml
expect_refusal "clock bound" "clock samples; at most 1000000 are allowed (max(1000000, 64 x the run's 201 input samples)) (fast.toml:11: clock.rate_hz" \
  "$U" -q evaluate --recipe fast.toml --data data --json fast.json
recipe '["A", "B"]' 1e300 > huge.toml
expect_refusal "clock 1e300" "huge.toml:11: clock.rate_hz: 1e+300 is out of range" "$U" -q evaluate --recipe huge.toml --data data

echo "== names with a comma, quotes and markup: quoted in CSV, escaped in HTML"
mkdir -p odd
cp -r data/A "odd/grass, \"wet\"" && cp -r data/B "odd/<b>ice&co"
recipe '["grass, \"wet\"", "<b>ice&co"]' > odd.toml
"$U" -q evaluate --recipe odd.toml --data odd --json odd.json --html odd.html --export-windows odd.csv > odd.txt
/usr/bin/python3 - odd.csv odd.json <<'PY'
import csv, json, sys
rows = list(csv.reader(open(sys.argv[1], newline="")))
assert rows[0][:2] == ["run", "label"], rows[0]
labels = {r[1] for r in rows[1:]}
assert labels == {'grass, "wet"', "<b>ice&co"}, labels
runs = {r[0] for r in rows[1:]}
assert 'grass, "wet"/01' in runs, runs
assert all(len(r) == len(rows[0]) for r in rows), "a row with another number of fields"
j = json.load(open(sys.argv[2]))
assert j["classes"] == ['grass, "wet"', "<b>ice&co"], j["classes"]
print(f"  CSV: {len(rows) - 1} windows, labels {sorted(labels)} read back intact")
PY
grep -q '"grass, ""wet"""' odd.csv || fail "CSV: the class with a comma and quotes is not quoted as RFC 4180 says"
grep -q '&lt;b&gt;ice&amp;co' odd.html || fail "HTML: the class name is not escaped"
if grep -q '<b>ice' odd.html; then fail "HTML: raw markup from a class name"; fi
echo "  HTML: class names escaped"
ls -a odd* | grep -q '\.tmp-' && fail "a temporary output file was left behind"
echo "PASS"
