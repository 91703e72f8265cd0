#!/usr/bin/env bash
# CLI test of the wheel-energy live path, driven as a user would:
#   simulate wheel_energy -> a session (known surfaces, artificial grass, '!identify artificial_grass'
#   and the identification manoeuvre, more grass, known surfaces again); train --setup wheel_energy
#   --quick -> model; stream with --surface-db: grass flagged unknown before the identification, an
#   identification event, grass recognised after, the surface database written; a second stream
#   run loads that database and recognises grass from the start; garbage lines and refused commands
#   are counted and reported, never fatal, and change no recognition; damaged files are refused.
# Usage: bash tests/cli/wheel_energy_stream_test.sh <path-to-underfoot>
set -euo pipefail

[[ $# -ge 1 ]] || { echo "usage: $0 <path-to-underfoot>" >&2; exit 2; }
U=$(realpath "$1")
[[ -x $U ]] || { echo "FAIL: $U is not an executable" >&2; exit 1; }
PY=/usr/bin/python3
[[ -x $PY ]] || { echo "FAIL: $PY is required for the JSON checks" >&2; exit 1; }
export LC_ALL=C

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
step "1. simulate wheel_energy -o rec.csv"
"$U" simulate wheel_energy -o "$W/rec.csv" >sim.out 2>sim.err || { FAIL_SHOW=(sim.out sim.err); fail "simulate exited non-zero"; }
cat sim.out
contains sim.out "wrote $W/rec.csv: 2331 frames (77.7 s), 31 runs; unknown surface from 36.000 s, identification from 48.000 s" "simulate summary"
grep -qx 'time_s,current_0,current_1,current_2,speed_0,speed_1,speed_2,setpoint_0,setpoint_1,setpoint_2,set_vx,set_vy,surface' rec.csv ||
  fail "no header line"
[[ $(grep -c '^!identify artificial_grass$' rec.csv) -eq 1 ]] || fail "expected one '!identify artificial_grass' line"
nframes=$(grep -c '^[0-9]' rec.csv)
[[ $nframes -eq 2331 ]] || fail "$nframes frame lines"
ok "session: $nframes frames, the identify command, truth column"

# ---------------------------------------------------------------------------------------------
step "2. train --setup wheel_energy --quick -o m.model"
t=$SECONDS
"$U" train --setup wheel_energy --quick -o "$W/m.model" >train.out 2>train.err || { FAIL_SHOW=(train.out train.err); fail "train exited non-zero"; }
cat train.out
contains train.out "wrote $W/m.model: 4 known surfaces, detector gaussian_nb on 1200 windows, memory a = 0.5" "train summary"
header=$(head -n 1 m.model)
[[ $header =~ ^UNDERFOOT-MODEL\ 1\ wheel_energy\ ([0-9]+)\ [0-9a-f]{8}$ ]] || fail "model header '$header'"
ok "model header '$header' ($((SECONDS - t)) s)"

# ---------------------------------------------------------------------------------------------
# check.py FILE MODE: MODE first (no database: grass unknown, then identified) or second (database
# loaded: grass known from the start, the command re-identifies it).
cat >check.py <<'EOF'
import json, sys
path, mode = sys.argv[1], sys.argv[2]
rows = [json.loads(l) for l in open(path, encoding="utf-8")]
types = {r["type"] for r in rows}
assert types <= {"recognition", "identify_started", "identified", "error", "identify_cancelled"}, types
rec = [r for r in rows if r["type"] == "recognition"]
keys = {"type", "recognition", "line", "time_s", "label", "decision", "unknown", "memberships", "p_different", "identifying", "truth", "window_truth", "latency_us"}
for i, r in enumerate(rec, start=1):
    assert set(r) == keys, f"recognition {i}: fields {sorted(r)}"
    assert r["recognition"] == i
    assert abs(sum(r["memberships"].values()) - 1) < 2e-3, r["memberships"]
    assert r["decision"] == ("unknown" if r["unknown"] else r["label"])
    assert set(r["p_different"]) == set(r["memberships"])
    if r["unknown"]:
        assert all(p > 0.5 for p in r["p_different"].values()), f"unknown needs 'different' against every model: {r}"
started = [r for r in rows if r["type"] == "identify_started"]
done = [r for r in rows if r["type"] == "identified"]
assert len(started) == 1 and len(done) == 1, (started, done)
s, d = started[0], done[0]
assert s["surface"] == d["surface"] == "artificial_grass"
assert d["samples_per_direction"] == [15] * 9, d
assert d["surfaces"][-1] == "artificial_grass" and len(d["surfaces"]) == 5
t_id, t_done = s["time_s"], d["time_s"]
grass_before = [r for r in rec if r["truth"] == "artificial_grass" and r["time_s"] < t_id]
grass_after = [r for r in rec if r["truth"] == "artificial_grass" and r["time_s"] > t_done]
known = [r for r in rec if r["truth"] not in (None, "artificial_grass")]
first_grass = min(r["time_s"] for r in rec if r["truth"] == "artificial_grass")
flagged = sum(r["unknown"] for r in grass_before)
after_ok = sum(r["decision"] == "artificial_grass" for r in grass_after)
known_flagged = sum(r["unknown"] for r in known)
print(f"   {len(rec)} recognitions; grass before the command: {flagged}/{len(grass_before)} flagged unknown; "
      f"identified at {t_done:.2f} s ({d['duration_s']:.1f} s after the command); grass after: {after_ok}/{len(grass_after)} "
      f"recognised; known surfaces flagged: {known_flagged}/{len(known)}")
assert len(grass_before) >= 8 and len(grass_after) >= 8
# Floors (measured with the quick model: 10/12 flagged, 10/12 after); a broken path gives ~0.
if mode == "first":
    assert not s["replaces"]
    assert flagged >= 0.5 * len(grass_before), "grass not flagged unknown before the identification"
    # The flag: one decision per second, the first one with a window mostly on grass.
    first_flag = min(r["time_s"] for r in grass_before if r["unknown"])
    print(f"   first unknown flag {first_flag - 36.0:.2f} s after driving onto grass (36.0 s)")
    assert first_flag - 36.0 < 6.0
else:
    assert s["replaces"], "the second run should re-identify the grass loaded from the database"
    assert flagged <= 0.3 * len(grass_before), "grass from the loaded database still flagged unknown"
    ok_before = sum(r["decision"] == "artificial_grass" for r in grass_before)
    print(f"   grass before the command recognised: {ok_before}/{len(grass_before)}")
    assert ok_before >= 0.6 * len(grass_before)
assert after_ok >= 0.6 * len(grass_after), "grass not recognised after the identification"
EOF

step "3. stream -m m.model --in rec.csv --surface-db db.sdb (no database yet)"
"$U" stream -m m.model --in rec.csv --surface-db "$W/db.sdb" >s1.jsonl 2>s1.err || { FAIL_SHOW=(s1.err); fail "stream exited non-zero"; }
cat s1.err
contains s1.err "stream: surface database $W/db.sdb: not found, starting from the model's 4 surfaces" "db note"
contains s1.err "stream: 2367 lines (2331 frames, 1 commands, 35 comment lines), 0 bad lines skipped, 1 session(s);" "stream summary"
contains s1.err ", 1 identification(s), 0 error event(s)" "stream summary"
contains s1.err "stream: agreement with the truth column: " "agreement summary"
"$PY" check.py s1.jsonl first || { FAIL_SHOW=(s1.jsonl); fail "stream output check (first run)"; }
grep -q '"type":"identified".*"saved":"'"$W"'/db.sdb"' s1.jsonl || fail "the identified event does not name the saved database"
[[ $(head -n 1 db.sdb) =~ ^UNDERFOOT-MODEL\ 1\ surface_db\ [0-9]+\ [0-9a-f]{8}$ ]] || fail "db.sdb header: $(head -n 1 db.sdb)"
grep -q '"source": "identified"' db.sdb || fail "db.sdb holds no identified surface"
ls "$W" | grep -q '\.tmp\.' && fail "a temporary database file was left behind"
ok "grass flagged, identified, recognised after; db.sdb written (checksummed)"

step "4. a second stream run reuses db.sdb"
"$U" stream -m m.model -i rec.csv --surface-db "$W/db.sdb" >s2.jsonl 2>s2.err || { FAIL_SHOW=(s2.err); fail "second stream exited non-zero"; }
contains s2.err "stream: surface database $W/db.sdb: 5 surfaces loaded" "db loaded"
"$PY" check.py s2.jsonl second || { FAIL_SHOW=(s2.jsonl); fail "stream output check (second run)"; }
ok "the identified surface persisted across runs"

# ---------------------------------------------------------------------------------------------
step "5. garbage lines and refused commands"
"$U" stream -q -m m.model -i rec.csv >clean.jsonl || fail "stream without database exited non-zero"
# Inserted after input lines 100, 200, ..., 1400 (so they become lines 101, 202, ..., 1414).
awk 'BEGIN { g[1] = "abc"; g[2] = ""; g[3] = "1,2,3"; g[4] = "nan,0,0,0,0,0,0,0,0,0,0,0,x";
             g[5] = "0.0001,0,0,0,0,0,0,0,0,0,0,0,laminate"; g[6] = "\001\377\033[2J"; g[7] = "!reboot";
             g[8] = "!identify laminate"; g[9] = "!identify-end"; g[10] = "99,0,0,0,0,0,0,0,0,0,inf,0,x";
             g[11] = "time_s,current_0"; g[12] = "!identify bad name"; g[13] = "!identify-cancel"; g[14] = "1,2" }
     { print } NR % 100 == 0 && NR <= 1400 { print g[NR / 100] }' rec.csv >garbage.csv
"$U" stream -m m.model -i garbage.csv >garbage.jsonl 2>garbage.err || { FAIL_SHOW=(garbage.err); fail "stream (garbage) exited non-zero"; }
FAIL_SHOW=(garbage.err)
for spec in "101:1: a frame has 13 fields (time_s, current_0..2, speed_0..2, setpoint_0..2, set_vx, set_vy, surface) after this header, found 1" \
            "202:1: empty line, expected a frame or a '!' command" \
            "303:1: a frame has 13 fields (time_s, current_0..2, speed_0..2, setpoint_0..2, set_vx, set_vy, surface) after this header, found 3" \
            "404:1: field 1 'time_s': expected a finite time in seconds, found 'nan'" \
            "505:1: field 1 'time_s': time 0.0001 s is not after the previous frame's" \
            "606:1: a frame has 13 fields" \
            "707:1: unknown command '!reboot'" \
            "1212:11: expected a surface name of 1..64 characters [A-Za-z0-9_-], found 'bad name'"; do
  contains garbage.err "garbage.csv:$spec" "bad-line report"
done
contains garbage.err "garbage.csv:808: 'laminate' is a measured surface of the database" "refused command reported"
contains garbage.err "garbage.csv:909: !identify-end: no identification is running" "refused command reported"
contains garbage.err "garbage.csv: further bad lines are skipped and counted, not shown" "bad-line limit"
grep -q "^garbage.csv:1414:" garbage.err && fail "the 11th bad line was reported (only the first 10 are shown)"
contains garbage.err ", 11 bad lines skipped, 1 session(s);" "bad lines counted"
contains garbage.err ", 1 identification(s), 3 error event(s)" "error events counted"
FAIL_SHOW=()
[[ $(grep -c '"type":"error"' garbage.jsonl) -eq 3 ]] || fail "expected 3 error events in the JSON output"
strip() { grep -v '"type":"error"' "$1" | sed -e 's/"line":[0-9]*,//' -e 's/"latency_us":[0-9.e+-]*//'; }
cmp -s <(strip clean.jsonl) <(strip garbage.jsonl) || fail "recognitions with garbage lines differ from the clean stream"
ok "bad lines and refused commands reported and counted; the same recognitions as without them"

"$U" stream -q -m m.model -i - <rec.csv >stdin.jsonl 2>stdin.err || fail "stream from stdin exited non-zero"
[[ ! -s stdin.err ]] || { FAIL_SHOW=(stdin.err); fail "stream -q wrote to stderr"; }
cmp -s <(strip clean.jsonl) <(strip stdin.jsonl) || fail "stream from stdin differs from the file"
ok "stdin gives the same output; -q is silent"

# ---------------------------------------------------------------------------------------------
step "6. damaged files"
"$PY" - m.model flipped.model <<'EOF' || fail "test setup"
import sys
data = bytearray(open(sys.argv[1], "rb").read())
i = data.index(b'"sigma"')
i = next(k for k in range(i, len(data)) if chr(data[k]) in "123456789")
data[i] = ord("7") if data[i] != ord("7") else ord("3")
open(sys.argv[2], "wb").write(data)
EOF
expect_error "model with one payload byte changed" "flipped.model: checksum mismatch" "$U" stream -m flipped.model -i rec.csv
head -c 3000 m.model >trunc.model
expect_error "truncated model" "trunc.model: truncated" "$U" stream -m trunc.model -i rec.csv
head -c 500 db.sdb >bad.sdb
expect_error "truncated surface database" "bad.sdb: truncated" "$U" stream -m m.model -i rec.csv --surface-db bad.sdb
expect_error "the model itself as the surface database" "--surface-db 'm.model' is the same file as the input -m 'm.model'" \
  "$U" stream -m m.model -i rec.csv --surface-db m.model
cp m.model other.model
expect_error "a model file as the surface database" "this is a 'wheel_energy' model, expected a 'surface_db' model" \
  "$U" stream -m m.model -i rec.csv --surface-db other.model
expect_error "train wheel_energy with -i" "train --setup wheel_energy simulates its sweeps; it takes no -i" \
  "$U" train --setup wheel_energy -i rec.csv -o "$W/x.model"

echo
echo "PASS: wheel_energy_stream_test.sh ($CHECKS checks, $((SECONDS - T0)) s)"
