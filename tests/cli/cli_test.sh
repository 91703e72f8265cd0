#!/usr/bin/env bash
# CLI test of the real `underfoot` binary, driven as a user would:
#   simulate -> CSV, evaluate -i (JSON + HTML), evaluate (simulated) == evaluate -i, train -> model
#   file, stream from a file and from stdin (with garbage lines), --max-strides, and the error
#   messages for missing files, a bad CSV value, damaged / newer model files and bad options.
# Usage: bash tests/cli/cli_test.sh <path-to-underfoot>
set -euo pipefail

[[ $# -ge 1 ]] || { echo "usage: $0 <path-to-underfoot>" >&2; exit 2; }
U=$(realpath "$1")
[[ -x $U ]] || { echo "FAIL: $U is not an executable" >&2; exit 1; }
PY=/usr/bin/python3
export LC_ALL=C  # byte-wise grep/sed/awk: the garbage lines contain invalid UTF-8
[[ -x $PY ]] || { echo "FAIL: $PY (Debian's python3) is required for the JSON checks" >&2; exit 1; }

ROOT=$(realpath "$(dirname "$0")/../..")
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
cd "$W"
source "$ROOT/tests/cli/lib.sh"  # golden (fail is redefined below)

CHECKS=0
step() { echo; echo "== $*"; }
ok() { CHECKS=$((CHECKS + 1)); echo "   ok: $*"; }
fail() {
  echo "FAIL: $*" >&2
  for f in "${FAIL_SHOW[@]:-}"; do [[ -n $f && -f $f ]] && { echo "--- $f:" >&2; head -c 3000 "$f" | cat -v >&2; echo >&2; }; done
  exit 1
}
FAIL_SHOW=()
# contains FILE FIXED-STRING DESCRIPTION
contains() { grep -qF -- "$2" "$1" || { FAIL_SHOW=("$1"); fail "$3: '$2' not found in $(basename "$1")"; }; }

# expect_error NAME PATTERN CMD...: the command must fail (exit != 0), print nothing on stdout and
# say PATTERN (fixed string) on stderr.
expect_error() {
  local name=$1 pattern=$2; shift 2
  local rc=0
  "$@" >"$W/err.out" 2>"$W/err.txt" || rc=$?
  FAIL_SHOW=("$W/err.out" "$W/err.txt")
  [[ $rc -ne 0 ]] || fail "$name: expected a non-zero exit status, got 0 (command: $*)"
  grep -qF -- "$pattern" "$W/err.txt" || fail "$name: stderr does not contain '$pattern' (exit $rc)"
  [[ ! -s $W/err.out ]] || fail "$name: expected no stdout output on error"
  FAIL_SHOW=()
  ok "$name -> exit $rc: $(head -n 1 "$W/err.txt")"
}

# ---------------------------------------------------------------------------------------------
step "1. simulate a recording with the default protocol (160 training + 110 test strides per surface)"
"$U" simulate foot_force -o "$W/walk.csv" >sim.out 2>sim.err || { FAIL_SHOW=(sim.out sim.err); fail "simulate exited non-zero"; }
cat sim.out
samples=$(sed -n 's/^wrote .* (10 walks, \([0-9]*\) samples)$/\1/p' sim.out)
[[ -n $samples ]] || { FAIL_SHOW=(sim.out); fail "simulate: summary line 'wrote ... (10 walks, N samples)' missing"; }
[[ $(head -n 1 walk.csv) == "time_s,left,right,label,trial" ]] || fail "CSV header is '$(head -n 1 walk.csv)'"
ok "CSV header time_s,left,right,label,trial"
rows=$(($(wc -l <walk.csv) - 1))
[[ $rows -eq $samples ]] || fail "CSV has $rows data rows, simulate reported $samples samples"
# 5 surfaces x (160 + 110 steady strides + warm-up) x ~76 samples per stride (3.8 s at 20 Hz).
((rows > 5 * 270 * 70 && rows < 5 * 300 * 85)) || fail "implausible row count $rows for 5 x 270 strides"
ok "$rows data rows (= reported samples; plausible for 5 x 270 strides of ~76 samples)"
"$PY" - walk.csv <<'EOF' || fail "CSV content check"
import sys, collections
walks = collections.OrderedDict()
prev = None
with open(sys.argv[1]) as f:
    next(f)
    for n, line in enumerate(f, start=2):
        t, l, r, label, trial = line.rstrip("\n").split(",")
        t, l, r, trial = float(t), int(l), int(r), int(trial)
        assert 0 <= l <= 1023 and 0 <= r <= 1023, f"line {n}: ADC value out of range: {line!r}"
        key = (label, trial)
        if key != prev:
            assert key not in walks, f"line {n}: walk {key} is not contiguous"
            walks[key] = 0
        elif abs(t - last_t - 0.05) > 1e-6:
            sys.exit(f"line {n}: time step {t - last_t:.4f} s, expected 0.050 s")
        walks[key] += 1
        prev, last_t = key, t
labels = {k[0] for k in walks}
assert len(walks) == 10 and len(labels) == 5, f"expected 10 walks on 5 surfaces, got {list(walks)}"
assert {k[1] for k in walks} == {0, 1}, "trials must be 0 (training) and 1 (test)"
for (label, trial), n in walks.items():
    assert trial == 1 or n > walks[(label, 1)], f"{label}: training walk ({n} rows) must be longer than the test walk"
print("   CSV walks:", ", ".join(f"{l}/{t}: {n}" for (l, t), n in walks.items()))
EOF
ok "10 contiguous walks on 5 surfaces, trials 0/1, ADC counts 0..1023, 50 ms time steps"

# ---------------------------------------------------------------------------------------------
step "2. evaluate -i walk.csv --json --html"
"$U" evaluate -i walk.csv --json "$W/res/eval.json" --html "$W/res/report.html" >eval.out 2>eval.err ||
  { FAIL_SHOW=(eval.out eval.err); fail "evaluate -i exited non-zero"; }
for heading in "(a) Binary one-vs-one" "(b) Multi-class" "(c) Fused descriptor" "(d) Online recognizer"; do
  contains eval.out "$heading" "evaluate stdout section heading"
done
ok "stdout has the four section headings (a)-(d)"
contains eval.out "JSON result: $W/res/eval.json" "evaluate stdout"
contains eval.out "HTML report: $W/res/report.html" "evaluate stdout"
contains eval.err "[(c) fused] 1/1 done" "evaluate progress on stderr"
ok "stdout names the JSON and HTML outputs; progress on stderr"
[[ -s res/report.html ]] || fail "HTML report res/report.html missing or empty"
heatmaps=$(grep -o '<svg class="heatmap"' res/report.html | wc -l)
[[ $heatmaps -eq 6 ]] || fail "HTML report has $heatmaps heatmaps, expected 6 (4 descriptors + fused + online)"
contains res/report.html "</html>" "HTML report complete"
ok "HTML report written, 6 heatmaps"
"$PY" - res/eval.json <<'EOF' || fail "evaluation JSON check"
import json, sys, math
j = json.load(open(sys.argv[1]))
classes = j["classes"]
assert len(classes) == 5, f"classes: {classes}"
assert j["source"] == "walk.csv", f"source: {j['source']!r}"
mc = j["multiclass"]
singles = ["rms", "mav", "var", "wl"]
fused = mc["fused"]["accuracy"]
for d in singles:
    a = mc[d]["accuracy"]
    assert fused > a, f"fused accuracy {fused:.3f} is not above {d}'s {a:.3f}"
print(f"   fused {fused:.3f} > " + ", ".join(f"{d} {mc[d]['accuracy']:.3f}" for d in singles))
per_class = j["protocol"]["multi_test_per_class"]
for name, m in mc.items():
    for key in ("confusion_counts", "confusion_row_normalised"):
        c = m[key]
        assert len(c) == 5 and all(len(r) == 5 for r in c), f"{name}.{key} is not 5x5: {c}"
    for r, row in enumerate(m["confusion_counts"]):
        assert sum(row) == per_class, f"{name}: row {r} has {sum(row)} test strides, expected {per_class}"
    for r, row in enumerate(m["confusion_row_normalised"]):
        assert math.isclose(sum(row), 1.0, abs_tol=1e-9), f"{name}: normalised row {r} sums to {sum(row)}"
    diag = sum(m["confusion_row_normalised"][i][i] for i in range(5)) / 5
    assert math.isclose(diag, m["accuracy"], abs_tol=1e-9), f"{name}: accuracy {m['accuracy']} != mean diagonal {diag}"
assert set(singles + ["fused"]) <= set(mc), f"multiclass entries: {sorted(mc)}"
print(f"   {len(mc)} confusion matrices, all 5x5, rows of {per_class} strides, accuracy = mean diagonal")
ovo = j["one_vs_one"]
assert len(ovo) == 96, f"one_vs_one has {len(ovo)} entries, expected 4 negatives x 4 descriptors x 6 k = 96"
positive = j["protocol"]["positive"]
negs = {e["negative"] for e in ovo}
assert len(negs) == 4 and positive not in negs and negs <= set(classes), f"negatives {negs} (positive {positive})"
assert {e["descriptor"] for e in ovo} == set(singles), "one_vs_one descriptors"
assert sorted({e["k"] for e in ovo}) == [1, 3, 5, 7, 9, 11], "one_vs_one k values"
assert len({(e["negative"], e["descriptor"], e["k"]) for e in ovo}) == 96, "duplicate one_vs_one entries"
for e in ovo:
    n = e["tp"] + e["fp"] + e["tn"] + e["fn"]
    assert n == 2 * j["protocol"]["binary_test_per_class"], f"one_vs_one entry with {n} test strides: {e}"
    assert math.isclose(e["accuracy"], (e["tp"] + e["tn"]) / n), f"accuracy inconsistent with counts: {e}"
print(f"   one_vs_one: 96 entries = 4 negatives x 4 descriptors x 6 k, positive {positive}")
EOF
ok "JSON: fused beats every single descriptor, 5x5 confusion matrices, 96 one-vs-one entries"
fused_i=$("$PY" -c 'import json,sys; print(json.load(open(sys.argv[1]))["multiclass"]["fused"]["accuracy"])' res/eval.json)

# ---------------------------------------------------------------------------------------------
step "3. evaluate without input (simulates the same default walk, seed 1) matches evaluate -i"
"$U" evaluate -q --json "$W/sim_eval.json" --html '' >eval2.out 2>eval2.err ||
  { FAIL_SHOW=(eval2.out eval2.err); fail "evaluate (simulated) exited non-zero"; }
[[ ! -s eval2.err ]] || { FAIL_SHOW=(eval2.err); fail "evaluate -q still wrote to stderr"; }
ok "-q: nothing on stderr"
[[ ! -e out ]] || fail "evaluate --html '' --json FILE still wrote to the default out/ directory"
ok "--html '': no report written (no default out/ directory created)"
contains eval2.out "(c) Fused descriptor" "simulated evaluate stdout"
"$PY" - res/eval.json sim_eval.json <<'EOF' || fail "simulated evaluation differs from evaluate -i on the simulated file"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
fa, fb = a["multiclass"]["fused"]["accuracy"], b["multiclass"]["fused"]["accuracy"]
assert fa == fb, f"fused accuracy: -i walk.csv {fa} vs simulated {fb}"
assert a["multiclass"] == b["multiclass"], "multiclass results differ"
assert a["one_vs_one"] == b["one_vs_one"], "one_vs_one results differ"
assert b["source"].startswith("simulated walk (seed 1"), f"source: {b['source']!r}"
print(f"   fused accuracy {fa:.4f} in both; all multiclass and one-vs-one results identical")
EOF
ok "same fused accuracy ($fused_i) and identical results"
golden json foot_force_eval sim_eval.json
ok "simulated evaluation identical to tests/golden/foot_force_eval.json"

# ---------------------------------------------------------------------------------------------
step "4. train a model"
"$U" train -q -i walk.csv -o "$W/models/m.model" >train.out 2>train.err || { FAIL_SHOW=(train.out train.err); fail "train exited non-zero"; }
cat train.out
contains train.out "wrote $W/models/m.model: 5 surfaces, 4 descriptor(s)" "train summary"
header=$(head -n 1 models/m.model)
[[ $header =~ ^UNDERFOOT-MODEL\ 1\ foot_force\ ([0-9]+)\ [0-9a-f]{8}$ ]] || fail "model header '$header' does not match 'UNDERFOOT-MODEL 1 foot_force <bytes> <crc32>'"
payload=${BASH_REMATCH[1]}
size=$(stat -c %s models/m.model)
[[ $((size - ${#header} - 1)) -eq $payload ]] || fail "header promises $payload payload bytes, file has $((size - ${#header} - 1))"
tail -c +$((${#header} + 2)) models/m.model | "$PY" -c '
import json, sys
p = json.load(sys.stdin)
assert len(p["classes"]) == 5, p["classes"]' || fail "model payload is not JSON with 5 classes"
ok "header '$header' matches the format, payload is $payload bytes of JSON"
"$U" train -q -i walk.csv -o "$W/models/wl.model" --descriptor wl >train_wl.out || fail "train --descriptor wl exited non-zero"
contains train_wl.out "5 surfaces, 1 descriptor(s)" "train --descriptor wl summary"
ok "--descriptor wl: a one-descriptor model"

# ---------------------------------------------------------------------------------------------
SURF=hard_smooth_wood
step "5. stream a file of 'left,right' lines from the test walk (trial 1) on $SURF"
awk -F, -v s="$SURF" '$4 == s && $5 == 1 {print $2 "," $3}' walk.csv >wood.txt
nlines=$(wc -l <wood.txt)
((nlines > 100 * 70)) || fail "only $nlines test rows for $SURF"
"$U" stream -m models/m.model -i wood.txt >clean.jsonl 2>clean.err || { FAIL_SHOW=(clean.err); fail "stream -i exited non-zero"; }
contains clean.err "stream: $nlines lines, " "stream summary"
contains clean.err ", 0 bad lines skipped" "stream summary"
# check_stream JSONL EXPECTED-LABEL MIN-FRACTION [MIN-N MAX-N]: prints "<n> <correct>"
check_stream() {
  "$PY" - "$@" <<'EOF'
import json, sys, math
path, expected, min_frac = sys.argv[1], sys.argv[2], float(sys.argv[3])
lo, hi = (int(sys.argv[4]), int(sys.argv[5])) if len(sys.argv) > 5 else (1, 10**9)
keys = {"stride", "sample", "line", "filled_samples", "label", "probabilities", "stride_samples", "latency_us"}
recs = []
for n, text in enumerate(open(path, encoding="utf-8"), start=1):
    r = json.loads(text)
    assert set(r) == keys, f"line {n}: fields {sorted(r)}"
    recs.append(r)
assert lo <= len(recs) <= hi, f"{len(recs)} strides recognised, expected {lo}..{hi}"
prev_line = 0
for i, r in enumerate(recs, start=1):
    assert r["stride"] == i, f"stride numbers not consecutive at {i}: {r['stride']}"
    assert r["line"] > prev_line, f"stride {i}: line {r['line']} not after {prev_line}"
    prev_line = r["line"]
    p = r["probabilities"]
    assert len(p) == 5, f"stride {i}: {len(p)} probabilities"
    assert math.isclose(sum(p.values()), 1.0, abs_tol=2e-3), f"stride {i}: probabilities sum to {sum(p.values())}"
    assert all(0.0 <= v <= 1.0 for v in p.values()), f"stride {i}: probability out of [0,1]: {p}"
    assert r["label"] in p and p[r["label"]] == max(p.values()), f"stride {i}: label {r['label']} is not the most probable: {p}"
    assert 38 <= r["stride_samples"] <= 152, f"stride {i}: stride_samples {r['stride_samples']}"
    assert r["latency_us"] >= 0, f"stride {i}: latency {r['latency_us']}"
correct = sum(r["label"] == expected for r in recs)
assert correct >= min_frac * len(recs), f"only {correct}/{len(recs)} strides labelled {expected}"
print(len(recs), correct)
EOF
}
res=$(check_stream clean.jsonl "$SURF" 0.8 90 120) || { FAIL_SHOW=(clean.jsonl); fail "stream output check (file input)"; }
read -r n correct <<<"$res"
ok "$n JSON lines from $nlines input lines, $correct labelled $SURF, probabilities sum to 1, label = argmax"

step "6. stream with garbage lines inserted (abc, 12, 5,99999, empty line, binary bytes)"
awk 'NR == 100 {print "abc"} NR == 200 {print "12"} NR == 300 {print "5,99999"} NR == 400 {print ""}
     NR == 500 {printf "\001\377\376,\200\n"} {print}' wood.txt >garbage.txt
# Inserted before input lines 100, 200, 300, 400, 500 -> at lines 100, 201, 302, 403, 504.
"$U" stream -m models/m.model -i garbage.txt >garbage.jsonl 2>garbage.err || { FAIL_SHOW=(garbage.err); fail "stream with garbage exited non-zero"; }
check_garbage() { # ERR-FILE NAME
  local err=$1 name=$2
  FAIL_SHOW=("$err")
  for ln in 100 201 302 403 504; do
    grep -qa "^$name:$ln:[0-9]*: .*; line skipped\$" "$err" || fail "stderr does not report bad line $ln as '$name:$ln:COLUMN: ...; line skipped'"
  done
  grep -qaF "$name:100:1: expected 'left,right' or 'seq,left,right' (integers), found 1 field(s) in 'abc'" "$err" || fail "message for 'abc' (line 100)"
  grep -qaF "$name:302:3: right value '99999' is not an ADC count 0..1023" "$err" || fail "message for '5,99999' (line 302)"
  local nbad
  nbad=$(grep -ac '; line skipped$' "$err")
  [[ $nbad -eq 5 ]] || fail "$nbad lines reported as skipped, expected 5"
  grep -qaF "stream: $((nlines + 5)) lines, $nlines samples, $n strides recognised, 5 bad lines skipped" "$err" || fail "stream summary with 5 bad lines"
  FAIL_SHOW=()
}
check_garbage garbage.err garbage.txt
ok "stderr names lines 100, 201, 302, 403, 504 and the summary counts 5 bad lines"
check_stream garbage.jsonl "$SURF" 0.8 "$n" "$n" >/dev/null || { FAIL_SHOW=(garbage.jsonl); fail "stream output check (garbage input)"; }
cmp -s <(cut -d, -f1,2,4- clean.jsonl | sed 's/"latency_us":[0-9.]*//') \
       <(cut -d, -f1,2,4- garbage.jsonl | sed 's/"latency_us":[0-9.]*//') ||
  fail "labels/probabilities with garbage lines differ from the clean stream (bad lines must be skipped without effect)"
ok "the same $n recognitions (labels, probabilities) as without the garbage"

step "7. stream from stdin ('-')"
"$U" stream -m models/m.model -i - <garbage.txt >stdin.jsonl 2>stdin.err || { FAIL_SHOW=(stdin.err); fail "stream -i - exited non-zero"; }
check_garbage stdin.err "<stdin>"
cmp -s <(sed 's/"latency_us":[0-9.]*//' garbage.jsonl) <(sed 's/"latency_us":[0-9.]*//' stdin.jsonl) ||
  fail "stream from stdin differs from stream from the file"
ok "stdin gives the same $n JSON lines; bad lines reported as <stdin>:LINE"
"$U" stream -m models/m.model <wood.txt >default_in.jsonl 2>/dev/null || fail "stream without -i (stdin default) exited non-zero"
[[ $(wc -l <default_in.jsonl) -eq $n ]] || fail "stream without -i: $(wc -l <default_in.jsonl) lines, expected $n"
ok "without -i, stdin is read"
"$U" stream -q -m models/m.model -i wood.txt --max-strides 5 >max5.jsonl 2>max5.err || fail "stream --max-strides 5 exited non-zero"
[[ $(wc -l <max5.jsonl) -eq 5 ]] || fail "--max-strides 5 gave $(wc -l <max5.jsonl) lines"
[[ ! -s max5.err ]] || { FAIL_SHOW=(max5.err); fail "stream -q wrote to stderr"; }
cmp -s <(sed 's/"latency_us":[0-9.]*//' max5.jsonl) <(head -n 5 clean.jsonl | sed 's/"latency_us":[0-9.]*//') ||
  fail "--max-strides 5 output is not the first 5 recognitions"
ok "--max-strides 5: exactly the first 5 recognitions; -q: silent stderr"

# ---------------------------------------------------------------------------------------------
step "8. error cases"
expect_error "evaluate, missing input file" "$W/missing.csv: cannot open" "$U" evaluate -q -i "$W/missing.csv" --json '' --html ''
expect_error "train, missing input file" "$W/missing.csv: cannot open" "$U" train -q -i "$W/missing.csv" -o "$W/x.model"
expect_error "stream, missing input file" "$W/missing.txt: cannot open" "$U" stream -m models/m.model -i "$W/missing.txt"
expect_error "stream, missing model file" "$W/missing.model: cannot open: No such file or directory" "$U" stream -m "$W/missing.model" -i wood.txt

head -n 60 walk.csv >bad.csv
sed -i '37s/^\([^,]*\),[^,]*,/\1,12x,/' bad.csv
[[ $(sed -n 37p bad.csv) == *",12x,"* ]] || fail "test setup: could not corrupt line 37 of bad.csv"
col=$(awk -F, 'NR == 37 {print length($1) + 2}' bad.csv)  # 1-based column of the second field
expect_error "CSV with a bad 'left' value at line 37 (train)" "bad.csv:37:$col: column 'left': expected an integer ADC count 0..1023, found '12x'" \
  "$U" train -q -i bad.csv -o "$W/x.model"
expect_error "CSV with a bad 'left' value at line 37 (evaluate)" "bad.csv:37:$col: column 'left': " "$U" evaluate -q -i bad.csv --json '' --html ''
head -n 60 walk.csv | sed '45s/^\([^,]*,[^,]*\),[^,]*,/\1,1024,/' >bad_right.csv
col=$(awk -F, 'NR == 45 {print length($1) + length($2) + 3}' bad_right.csv)
expect_error "CSV with right = 1024 at line 45" "bad_right.csv:45:$col: column 'right': expected an integer ADC count 0..1023, found '1024'" \
  "$U" train -q -i bad_right.csv -o "$W/x.model"
[[ ! -e x.model ]] || fail "a model file was written although train failed"

head -c 2000 models/m.model >trunc.model
expect_error "truncated model (head -c 2000)" "trunc.model: truncated: the header promises $payload payload bytes, the file has $((2000 - ${#header} - 1))" \
  "$U" stream -m trunc.model -i wood.txt
# Change one digit of the payload to another digit: still valid JSON, only the CRC can tell.
"$PY" - models/m.model flipped.model <<'EOF' || fail "test setup: flipping a payload byte"
import sys
data = bytearray(open(sys.argv[1], "rb").read())
nl = data.index(b"\n")
i = next(i for i in range(nl + len(data) // 2, len(data)) if chr(data[i]).isdigit())
data[i] = ord("7") if data[i] != ord("7") else ord("3")
open(sys.argv[2], "wb").write(data)
EOF
cmp -s models/m.model flipped.model && fail "test setup: flipped.model is identical to the model"
expect_error "model with one payload byte changed" "flipped.model: checksum mismatch" "$U" stream -m flipped.model -i wood.txt
sed '1s/^UNDERFOOT-MODEL 1 /UNDERFOOT-MODEL 99 /' models/m.model >v99.model
[[ $(head -n 1 v99.model) == "UNDERFOOT-MODEL 99 "* ]] || fail "test setup: version not changed"
expect_error "model with header version 99" "v99.model: model format version 99 is newer than this build" "$U" stream -m v99.model -i wood.txt
printf 'hello\n' >notamodel.model
expect_error "not a model file" "notamodel.model: not an Underfoot model file" "$U" stream -m notamodel.model -i wood.txt

expect_error "unknown --descriptor" "--descriptor: unknown 'foo' (rms, mav, var, wl, var_centred, fused)" \
  "$U" train -q -i walk.csv -o "$W/x.model" --descriptor foo
expect_error "--window larger than the stride" "--window 100 exceeds the stride length M = 76" \
  "$U" train -q -i walk.csv -o "$W/x.model" --window 100
expect_error "--window beyond the option range" "--window: Value 600 not in range 0 to 512" \
  "$U" train -q -i walk.csv -o "$W/x.model" --window 600
[[ ! -e x.model ]] || fail "a model file was written although train failed"
ok "no model file written by the failed train runs"

step "export for the microcontroller (docs/mcu.md)"
"$U" export -m models/m.model --target cortex-m0plus -o "$W/mcu/model.h" --input wood.txt --input-out "$W/mcu/input.h" \
  >export_bad.out 2>export_bad.err && fail "export accepted a stream text file as a recording CSV"
"$U" export -m models/m.model --target cortex-m0plus -o "$W/mcu/model.h" --input walk.csv --max-input 5000 \
  --input-out "$W/mcu/input.h" --host-out "$W/mcu/host.txt" >export.out 2>export.err || { FAIL_SHOW=(export.out export.err); fail "export exited non-zero"; }
contains export.out "state RAM on cortex-m0plus: " "export prints the state's RAM"
contains mcu/model.h 'inline constexpr char kTarget[] = "cortex-m0plus";' "the header names the target"
contains mcu/model.h "static_assert(sizeof(State) == kStateRamBytes" "the header checks the state's size"
contains mcu/input.h "kSamples = 5000;" "the input header holds --max-input samples"
tail -n 1 mcu/host.txt | grep -qE '^done [0-9]+$' || fail "host output does not end with 'done N'"
ok "export writes the model, input and host-output files"
expect_error "export --fixed-point of a kNN model" "--fixed-point: int16 thresholds are for random forests" \
  "$U" export -m models/m.model --fixed-point -o "$W/mcu/x.h"
expect_error "export --input without --input-out" "--input needs --input-out" "$U" export -m models/m.model -o "$W/mcu/x.h" --input walk.csv
expect_error "export of a damaged model" "notamodel.model: not an Underfoot model file" "$U" export -m notamodel.model -o "$W/mcu/x.h"
expect_error "export for an unknown target" "--target: cortex-m7 not in" "$U" export -m models/m.model --target cortex-m7 -o "$W/mcu/x.h"
[[ ! -e mcu/x.h ]] || fail "a header was written although export failed"

# ---------------------------------------------------------------------------------------------
step "train and load agree (issue 20): a one-surface recording is refused at train, nothing is written"
first=$(awk -F, 'NR == 2 { print $4; exit }' walk.csv)
awk -F, -v s="$first" 'NR == 1 || $4 == s' walk.csv >one_surface.csv
expect_error "train on one surface" "needs at least 2 surfaces, the recording has 1: '$first'" \
  "$U" train -i one_surface.csv -o "$W/one.model"
[[ ! -e one.model ]] || fail "train wrote a model of one surface"
ok "train refuses a one-surface recording with the recording's terms, and writes nothing"
"$U" train -i walk.csv -o "$W/edge.model" --points 64 --window 2 --warmup-strides 0 >edge.out 2>edge.err \
  || { FAIL_SHOW=(edge.out edge.err); fail "train at the edges of --points / --window exited non-zero"; }
"$U" export -m edge.model -o "$W/mcu/edge.h" >edge_export.out 2>edge_export.err \
  || { FAIL_SHOW=(edge_export.out edge_export.err); fail "export refused a model that train wrote at the edges of its options"; }
ok "a model trained at --points 64 --window 2 is exported"

step "recipes --keys TYPE: a model's [model] keys, from the declaration the model file uses"
"$U" recipes --keys svm >"$W/keys_svm.txt"
contains "$W/keys_svm.txt" "[model]  type = \"svm\"" "recipes --keys svm"
contains "$W/keys_svm.txt" "C = 1   (number (0, 1000000000000])" "recipes --keys svm"
contains "$W/keys_svm.txt" "probability = true   (true/false)" "recipes --keys svm"
ok "recipes --keys svm lists C with its range and probability"
expect_error "recipes --keys, neither a method nor a model" "not a method (foot_force" "$U" recipes --keys forest

echo
echo "PASS: cli_test.sh ($CHECKS checks)"
