#!/usr/bin/env bash
# CLI test of the impact pad's live path, driven as a user would:
#   train --setup impact_pad --quick -> model file; simulate impact_pad on 3 terrains -> frame file
#   + ground truth; stream it: one JSON line per impact, labels scored against the truth; garbage
#   lines skipped, reported with line:column and counted, without changing any recognition; stdin;
#   --max-impacts; a model with one flipped byte or truncated is refused with a clear message.
# Usage: bash tests/cli/impact_pad_stream_test.sh <path-to-underfoot>
set -euo pipefail

[[ $# -ge 1 ]] || { echo "usage: $0 <path-to-underfoot>" >&2; exit 2; }
U=$(realpath "$1")
[[ -x $U ]] || { echo "FAIL: $U is not an executable" >&2; exit 1; }
PY=/usr/bin/python3
[[ -x $PY ]] || { echo "FAIL: $PY (Debian's python3) is required for the JSON checks" >&2; exit 1; }
export LC_ALL=C  # byte-wise awk/grep: the garbage lines contain invalid UTF-8

W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
cd "$W"

CHECKS=0
T0=$SECONDS
step() { echo; echo "== $* (t = $((SECONDS - T0)) s)"; }
ok() { CHECKS=$((CHECKS + 1)); echo "   ok: $*"; }
FAIL_SHOW=()
fail() {
  echo "FAIL: $*" >&2
  for f in "${FAIL_SHOW[@]:-}"; do [[ -n $f && -f $f ]] && { echo "--- $f:" >&2; head -c 3000 "$f" | cat -v >&2; echo >&2; }; done
  exit 1
}
contains() { grep -qF -- "$2" "$1" || { FAIL_SHOW=("$1"); fail "$3: '$2' not found in $(basename "$1")"; }; }
# expect_error NAME PATTERN CMD...: non-zero exit, nothing on stdout, PATTERN (fixed string) on stderr.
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
step "1. train --setup impact_pad --quick (200 simulated runs x 10 impacts, 20 trees)"
t=$SECONDS
"$U" train --setup impact_pad --quick -o "$W/m.model" >train.out 2>train.err || { FAIL_SHOW=(train.out train.err); fail "train exited non-zero"; }
cat train.out
contains train.out "wrote $W/m.model: 10 terrains, " "train summary"
contains train.out "unknown score at alpha 0.01 calibrated on its runs" "train summary: the unknown score"
contains train.err "[fit the classifier] 20/20 done" "train progress on stderr"
header=$(head -n 1 m.model)
[[ $header =~ ^UNDERFOOT-MODEL\ 1\ impact_pad\ ([0-9]+)\ [0-9a-f]{8}$ ]] || fail "model header '$header'"
ok "model header '$header' ($((SECONDS - t)) s)"

# ---------------------------------------------------------------------------------------------
# Three terrains of three kinds (soft, hard, granular), one held-out run each (trial 5, set 0).
TERRAINS=foam_mat,metal_plate,dry_mulch
step "2. simulate impact_pad --terrains $TERRAINS --impacts 10"
"$U" simulate impact_pad -o "$W/rec.csv" --terrains "$TERRAINS" --impacts 10 >sim.out 2>sim.err ||
  { FAIL_SHOW=(sim.out sim.err); fail "simulate exited non-zero"; }
cat sim.out
contains sim.out "wrote $W/rec.csv (3 runs, " "simulate summary"
contains sim.out "30 impacts); ground truth $W/rec.truth.csv" "simulate summary"
[[ $(head -n 1 rec.truth.csv) == "run,terrain,trial,set,impact,start_s,end_s,peak_force_n" ]] || fail "truth header: $(head -n 1 rec.truth.csv)"
[[ $(($(wc -l <rec.truth.csv) - 1)) -eq 30 ]] || fail "truth file has $(($(wc -l <rec.truth.csv) - 1)) impacts, expected 30"
grep -q '^clock,time_s,values$' rec.csv || fail "frame file has no header line"
nlines=$(wc -l <rec.csv)
nslow=$(grep -c '^s,' rec.csv)
nfast=$(grep -c '^f,' rec.csv)
ok "frame file: $nlines lines ($nslow slow, $nfast fast frames), truth: 30 impacts"

# ---------------------------------------------------------------------------------------------
step "3. stream -m m.model -i rec.csv"
t=$SECONDS
"$U" stream -m m.model -i rec.csv >clean.jsonl 2>clean.err || { FAIL_SHOW=(clean.err); fail "stream exited non-zero"; }
cat clean.err
contains clean.err "stream: $nlines lines ($nslow slow frames, $nfast fast frames, " "stream summary"
contains clean.err ", 0 bad lines skipped, 3 session(s)" "stream summary"
contains clean.err "unknown ground: " "stream summary: the unknown score"
# The accuracy floor: 0.6 of the impacts labelled with their run's terrain (chance: 0.1). The
# stream equals batch extraction exactly (tests/pipelines/impact_pad_stream_test.cpp), so this only
# checks that the model file carries a working classifier to the live path. On held-out runs the
# quick model errs run by run, not impact by impact (the trial's conditions move all of its
# impacts together: e.g. wood_board's trial-5 run reads as concrete_block), so accuracy moves in
# steps of 1/3 here; 0.6 tolerates one wholly confused run, while a broken path (wrong classes,
# features or config) falls to ~0.1.
FLOOR=0.6
"$PY" - clean.jsonl rec.truth.csv "$FLOOR" >score.txt <<'EOF' || { cat score.txt; FAIL_SHOW=(clean.jsonl); fail "stream output check"; }
import csv, json, math, sys
path, truth_path, floor = sys.argv[1], sys.argv[2], float(sys.argv[3])
truth = list(csv.DictReader(open(truth_path)))
keys = {"impact", "line", "session", "onset_s", "offset_s", "label", "probabilities", "memory_label", "memory_probabilities", "p_value", "unknown", "latency_us"}
recs = []
for n, text in enumerate(open(path, encoding="utf-8"), start=1):
    r = json.loads(text)
    assert set(r) == keys, f"line {n}: fields {sorted(r)}"
    recs.append(r)
assert len(recs) == len(truth), f"{len(recs)} JSON lines for {len(truth)} simulated impacts (one per impact expected)"
used = set()
correct = memory_correct = 0
prev_line = 0
latencies = []
for i, r in enumerate(recs, start=1):
    assert r["impact"] == i, f"impact numbers not consecutive at {i}: {r['impact']}"
    assert r["line"] > prev_line, f"impact {i}: line {r['line']} not after {prev_line}"
    prev_line = r["line"]
    assert r["offset_s"] > r["onset_s"], f"impact {i}: offset before onset"
    for key, label in (("probabilities", "label"), ("memory_probabilities", "memory_label")):
        p = r[key]
        assert len(p) == 10, f"impact {i}: {len(p)} {key}"
        assert math.isclose(sum(p.values()), 1.0, abs_tol=2e-3), f"impact {i}: {key} sum to {sum(p.values())}"
        assert all(0.0 <= v <= 1.0 for v in p.values()), f"impact {i}: {key} out of [0, 1]"
        assert p[r[label]] == max(p.values()), f"impact {i}: {label} {r[label]} is not the most probable of {key}"
    # Vote shares of 20 trees are multiples of 0.05.
    assert all(abs(v * 20 - round(v * 20)) < 1e-3 for v in r["probabilities"].values()), f"impact {i}: not vote shares"
    j = min(range(len(truth)), key=lambda k: abs(float(truth[k]["start_s"]) - r["onset_s"]))
    d = abs(float(truth[j]["start_s"]) - r["onset_s"])
    assert d < 0.2, f"impact {i}: onset {r['onset_s']} is {d:.3f} s from the nearest simulated impact"
    assert j not in used, f"impact {i}: simulated impact {j} found twice"
    used.add(j)
    assert r["session"] == int(truth[j]["run"]) + 1, f"impact {i}: session {r['session']}, run {truth[j]['run']}"
    correct += r["label"] == truth[j]["terrain"]
    memory_correct += r["memory_label"] == truth[j]["terrain"]
    latencies.append(r["latency_us"])
    # The unknown score (docs/open_set.md): a p-value per impact, flagged below alpha = 1 %.
    assert 0.0 < r["p_value"] <= 1.0 and r["unknown"] == (r["p_value"] < 0.01), f"impact {i}: {r['p_value']} {r['unknown']}"
n = len(recs)
latencies.sort()
print(f"   {n} impacts, each matched to its own simulated impact (onset within 0.2 s)")
print(f"   accuracy: forest {correct}/{n} = {correct / n:.3f}, with memory {memory_correct}/{n} = {memory_correct / n:.3f} (floor {floor})")
print(f"   latency (features + predict + memory): median {latencies[n // 2] / 1000:.1f} ms, max {latencies[-1] / 1000:.1f} ms")
assert correct >= floor * n, f"forest accuracy {correct}/{n} below the floor {floor}"
assert memory_correct >= floor * n, f"memory accuracy {memory_correct}/{n} below the floor {floor}"
# Known terrains (runs of a trial training never saw): flagged about alpha of the time. 30 impacts
# in 3 runs cannot measure 1 %; more than 5 of them (17 %) would mean the score is not calibrated.
flagged = sum(r["unknown"] for r in recs)
print(f"   unknown ground: {flagged} of {n} impacts of known terrains flagged (alpha 1 %)")
assert flagged <= 5, f"{flagged} of {n} impacts of known terrains flagged unknown"
EOF
cat score.txt
ok "one JSON line per impact, accuracy above $FLOOR ($((SECONDS - t)) s)"

# ---------------------------------------------------------------------------------------------
step "4. stream with 12 garbage lines inserted"
# Inserted after input lines 100, 200, ... 1200 (so they become lines 101, 202, ..., 1212).
awk 'BEGIN { g[1] = "abc"; g[2] = ""; g[3] = "s,1,2"; g[4] = "f,nan,0,0"; g[5] = "f,0.001,0.5x,0";
             g[6] = "\001\377\033[2J"; g[7] = "f,0.0000001,0,0"; g[8] = "x,1,2,3"; g[9] = "f,1,2,3,4";
             g[10] = "s,1,1,2,3,4,5,6,7,8,9,10,11,12,0,0,inf,20"; g[11] = "f,,,"; g[12] = "clock,time_s,values" }
     { print } NR % 100 == 0 && NR <= 1200 { print g[NR / 100] }' rec.csv >garbage.csv
[[ $(($(wc -l <garbage.csv) - nlines)) -eq 12 ]] || fail "test setup: garbage.csv has $(($(wc -l <garbage.csv) - nlines)) extra lines"
"$U" stream -m m.model -i garbage.csv >garbage.jsonl 2>garbage.err || { FAIL_SHOW=(garbage.err); fail "stream (garbage) exited non-zero"; }
FAIL_SHOW=(garbage.err)
for spec in "101:1: field 1 'clock': expected the clock 's' (slow frame) or 'f' (fast frame), found 'abc'" \
            "202:1: empty line" \
            "303:1: a slow frame has 18 fields" \
            "404:3: field 2 'time_s': expected a finite time in seconds, found 'nan'" \
            "505:9: field 3 'acoustic': expected a finite microphone sample" \
            "606:1: field 1 'clock': expected the clock 's' (slow frame) or 'f' (fast frame), found '\\x01\\xff\\x1b[2J'" \
            "707:3: field 2 'time_s': time 1e-07 s is not after the previous fast frame's" \
            "808:1: field 1 'clock'" \
            "909:1: a fast frame has 4 fields (f,time_s,acoustic,capacitive), found 5" \
            "1010:36: field 17 'az_g': expected a finite acceleration in g (float), found 'inf'"; do
  contains garbage.err "garbage.csv:$spec" "bad-line report"
done
contains garbage.err "garbage.csv: further bad lines are skipped and counted, not shown" "bad-line report limit"
grep -q "^garbage.csv:1111:" garbage.err && fail "the 11th bad line was reported (only the first 10 are shown)"
contains garbage.err ", 30 impacts recognised, 12 bad lines skipped, 3 session(s)" "stream summary with garbage"
FAIL_SHOW=()
ok "the first 10 bad lines named with line:column, field and what was expected; 12 counted"
strip() { sed -e 's/"line":[0-9]*,//' -e 's/"latency_us":[0-9.]*//' "$1"; }
cmp -s <(strip clean.jsonl) <(strip garbage.jsonl) ||
  fail "recognitions with garbage lines differ from the clean stream (bad lines must be skipped without effect)"
ok "the same 30 recognitions (times, labels, probabilities, memory) as without the garbage"

step "5. stdin and --max-impacts"
"$U" stream -q -m m.model -i - <garbage.csv >stdin.jsonl 2>stdin.err || { FAIL_SHOW=(stdin.err); fail "stream -i - exited non-zero"; }
[[ ! -s stdin.err ]] || { FAIL_SHOW=(stdin.err); fail "stream -q wrote to stderr"; }
cmp -s <(strip garbage.jsonl) <(strip stdin.jsonl) || fail "stream from stdin differs from stream from the file"
ok "stdin: the same recognitions; -q: silent stderr"
"$U" stream -m m.model -i rec.csv --max-impacts 5 >max5.jsonl 2>max5.err || fail "stream --max-impacts 5 exited non-zero"
[[ $(wc -l <max5.jsonl) -eq 5 ]] || fail "--max-impacts 5 gave $(wc -l <max5.jsonl) lines"
cmp -s <(strip max5.jsonl) <(head -n 5 clean.jsonl | sed -e 's/"line":[0-9]*,//' -e 's/"latency_us":[0-9.]*//') ||
  fail "--max-impacts 5 output is not the first 5 recognitions"
ok "--max-impacts 5: the first 5 recognitions"

# ---------------------------------------------------------------------------------------------
step "5b. learn a terrain from a recording's first seconds, then forget it (docs/open_set.md)"
"$U" learn -m m.model --label new_ground -i rec.csv --seconds 15 -o learned.model >learn.out 2>learn.err ||
  { FAIL_SHOW=(learn.out learn.err); fail "learn exited non-zero"; }
cat learn.out
contains learn.out "learned new_ground from 7 impacts of rec.csv" "learn summary"
contains learn.out " impacts of rec.csv: refitted on the reservoir of " "learn summary"
contains learn.out "; the model has 11 terrains" "learn summary"
"$U" stream -m learned.model -i rec.csv >learned.jsonl 2>/dev/null || fail "stream on the learned model exited non-zero"
"$PY" - learned.jsonl rec.csv <<'EOF' || fail "the learned model's stream"
import json, sys
recs = [json.loads(l) for l in open(sys.argv[1])]
assert len(recs) == 30 and all(len(r["probabilities"]) == 11 and "new_ground" in r["probabilities"] for r in recs)
# The impacts that end within 15 s of the first frame (the learned ones, of the first run) are
# mostly the new terrain now.
t0 = next(float(l.split(",")[1]) for l in open(sys.argv[2]) if l[:2] in ("s,", "f,"))
first = [r for r in recs if r["offset_s"] <= t0 + 15]
assert sum(r["label"] == "new_ground" for r in first) >= len(first) // 2, [r["label"] for r in first]
print(f"   {sum(r['label'] == 'new_ground' for r in first)} of the {len(first)} learned impacts now new_ground")
EOF
# Live: `!learn new_ground 15` before the first frame takes the impacts `learn --seconds 15` takes:
# the same model file, byte for byte (--model-out is written after the learn).
{ echo '!learn new_ground 15'; cat rec.csv; } >rec_learn.csv
"$U" stream -m m.model -i rec_learn.csv --model-out live.model --health live_health.json >live.jsonl 2>live.err ||
  { FAIL_SHOW=(live.err); fail "stream with !learn exited non-zero"; }
grep -q '"event":"learned","class":"new_ground"' live.jsonl || { FAIL_SHOW=(live.jsonl); fail "no learned event"; }
cmp -s live.model learned.model || fail "!learn new_ground 15 on the stream wrote another model than learn --seconds 15"
"$PY" - live_health.json <<'EOF' || fail "the health report's learning part"
import json, sys
h = json.load(open(sys.argv[1]))
assert h["learning"]["learned"] == 1 and len(h["learning"]["classes"]) == 11 and h["input"]["command_lines"] == 1, h
EOF
ok "!learn new_ground 15 before the first frame = learn --seconds 15, the same file; the health report counts it"
expect_error "forget a trained terrain" "forget: foam_mat is one of the terrains the model was trained on" \
  "$U" learn -m learned.model --forget foam_mat
expect_error "learn from a damaged recording" "garbage.csv:101:1: field 1 'clock'" \
  "$U" learn -m m.model --label other -i garbage.csv -o "$W/x.model"
expect_error "learn a name it has" "foam_mat" "$U" learn -m m.model --label foam_mat -i rec.csv -o "$W/x.model"
"$U" learn -m learned.model --forget new_ground >forget.out 2>&1 || { FAIL_SHOW=(forget.out); fail "forget exited non-zero"; }
contains forget.out "forgot new_ground: refitted on the reservoir of " "forget summary"
contains forget.out "; the model has 10 terrains" "forget summary"
ok "learn --seconds 15 adds a terrain (11), stream uses it, --forget drops it (10); a trained one is kept"

step "6. damaged models and bad options"
"$PY" - m.model flipped.model <<'EOF' || fail "test setup: flipping a payload byte"
import sys
data = bytearray(open(sys.argv[1], "rb").read())
nl = data.index(b"\n")
i = next(i for i in range(nl + len(data) // 2, len(data)) if chr(data[i]).isdigit())
data[i] = ord("7") if data[i] != ord("7") else ord("3")
open(sys.argv[2], "wb").write(data)
EOF
cmp -s m.model flipped.model && fail "test setup: flipped.model is identical to the model"
expect_error "impact_pad model with one payload byte changed" "flipped.model: checksum mismatch" "$U" stream -m flipped.model -i rec.csv
head -c 5000 m.model >trunc.model
expect_error "truncated impact_pad model" "trunc.model: truncated: the header promises" "$U" stream -m trunc.model -i rec.csv
expect_error "stream, missing input" "$W/missing.csv: cannot open the input: No such file or directory" "$U" stream -m m.model -i "$W/missing.csv"
expect_error "simulate, unknown terrain" "--terrains: unknown terrain 'lava' (known: wood_board, foam_mat," \
  "$U" simulate impact_pad -o "$W/x.csv" --terrains gravel,lava
expect_error "train impact_pad with -i" "train --setup impact_pad simulates its protocol; it takes no -i" \
  "$U" train --setup impact_pad -i rec.csv -o "$W/x.model"
expect_error "train foot_force without -i" "train --setup foot_force needs -i/--input" "$U" train -o "$W/x.model"
[[ ! -e x.model && ! -e x.csv ]] || fail "a file was written although the command failed"

echo
echo "PASS: impact_pad_stream_test.sh ($CHECKS checks, $((SECONDS - T0)) s)"
