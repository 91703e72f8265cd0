#!/usr/bin/env bash
# `underfoot stream` reading a (pseudo-)serial device, as from an Arduino over USB: socat makes a
# pty pair, the test writes 'left,right\r\n' lines of a simulated test walk into one end in bursts
# and `underfoot stream -i <other end> --max-strides N` must print N JSON recognitions and exit.
# Usage: bash tests/cli/stream_pty_test.sh <path-to-underfoot>
# Exit 77 (skip) when socat is not installed.
set -euo pipefail

[[ $# -ge 1 ]] || { echo "usage: $0 <path-to-underfoot>" >&2; exit 2; }
U=$(realpath "$1")
[[ -x $U ]] || { echo "FAIL: $U is not an executable" >&2; exit 1; }
if ! command -v socat >/dev/null 2>&1; then
  echo "SKIP: socat is not installed (Debian package 'socat'); cannot create a pseudo-terminal pair"
  exit 77
fi
PY=/usr/bin/python3
[[ -x $PY ]] || { echo "FAIL: $PY (Debian's python3) is required for the JSON checks" >&2; exit 1; }
export LC_ALL=C

N=20                 # strides to recognise
SURF=hard_smooth_wood
TIMEOUT_S=30

W=$(mktemp -d)
SOCAT_PID=""
STREAM_PID=""
FEED_PID=""
cleanup() {
  [[ -n $FEED_PID ]] && kill "$FEED_PID" 2>/dev/null || true
  [[ -n $STREAM_PID ]] && kill "$STREAM_PID" 2>/dev/null || true
  [[ -n $SOCAT_PID ]] && kill "$SOCAT_PID" 2>/dev/null || true
  wait 2>/dev/null || true
  rm -rf "$W"
}
trap cleanup EXIT
cd "$W"

step() { echo; echo "== $*"; }
ok() { echo "   ok: $*"; }
fail() {
  echo "FAIL: $*" >&2
  for f in socat.log stream.err out.jsonl; do [[ -s $W/$f ]] && { echo "--- $f:" >&2; tail -n 20 "$W/$f" >&2; }; done
  exit 1
}

step "1. simulate a short walk and train a model"
# Training needs the default protocol's training strides; the test walk only needs N + warm-up.
"$U" simulate -q foot_force -o walk.csv --test-strides 40 >sim.out || fail "simulate exited non-zero"
"$U" train -q -i walk.csv -o m.model >train.out || fail "train exited non-zero"
grep -qF "5 surfaces" train.out || fail "train summary: $(cat train.out)"
awk -F, -v s="$SURF" '$4 == s && $5 == 1 {printf "%s,%s\r\n", $2, $3}' walk.csv >arduino.txt
nlines=$(wc -l <arduino.txt)
((nlines > (N + 5) * 76)) || fail "test walk on $SURF has only $nlines lines, need > $(((N + 5) * 76))"
ok "model trained; $nlines 'left,right\\r\\n' lines of the $SURF test walk"

step "2. create a pty pair with socat"
socat -d -d pty,raw,echo=0,link="$W/dev_arduino" pty,raw,echo=0,link="$W/dev_host" 2>socat.log &
SOCAT_PID=$!
for _ in $(seq 100); do
  [[ -e $W/dev_arduino && -e $W/dev_host ]] && break
  kill -0 "$SOCAT_PID" 2>/dev/null || fail "socat exited early"
  sleep 0.05
done
[[ -e $W/dev_arduino && -e $W/dev_host ]] || fail "socat did not create both pty links within 5 s"
host_pts=$(readlink -f "$W/dev_host")
[[ -c $host_pts ]] || fail "$W/dev_host -> $host_pts is not a character device"
ok "dev_arduino -> $(readlink -f "$W/dev_arduino"), dev_host -> $host_pts"

step "3. start 'underfoot stream -i dev_host --max-strides $N' and feed it like an Arduino"
"$U" stream -m m.model -i "$W/dev_host" --max-strides "$N" >out.jsonl 2>stream.err &
STREAM_PID=$!
# Wait until the stream has opened the device, so that no line is written before anyone reads.
opened=0
for _ in $(seq 100); do
  for fd in /proc/"$STREAM_PID"/fd/*; do
    [[ $(readlink "$fd" 2>/dev/null) == "$host_pts" ]] && { opened=1; break; }
  done
  ((opened)) && break
  kill -0 "$STREAM_PID" 2>/dev/null || fail "stream exited before opening the device: $(cat stream.err)"
  sleep 0.05
done
((opened)) || fail "stream did not open $host_pts within 5 s"
ok "stream (pid $STREAM_PID) has $host_pts open"
# The feeder runs in the background so that a blocked write can never hang the test.
(
  exec 3>"$W/dev_arduino"
  burst=400          # lines per burst (20 s of samples at 20 Hz), one burst every 0.1 s
  sent=0
  while ((sent < nlines)) && kill -0 "$STREAM_PID" 2>/dev/null; do
    # One process per burst: sed keeps the \r bytes untouched, and only a write error (nobody
    # reading any more) ends the feed. (tail | head raced under pipefail: tail got SIGPIPE when
    # head had its lines first, which looked like a write error and stopped the feed.)
    sed -n "$((sent + 1)),$((sent + burst))p" arduino.txt >&3 || break
    sent=$((sent + burst))
    sleep 0.1
  done
  echo "   fed $((sent < nlines ? sent : nlines)) of $nlines lines in bursts of $burst"
) &
FEED_PID=$!
start=$SECONDS
# Wait for the stream to stop by itself after N strides.
while kill -0 "$STREAM_PID" 2>/dev/null; do
  ((SECONDS - start < TIMEOUT_S)) || fail "stream did not exit within ${TIMEOUT_S} s (got $(wc -l <out.jsonl) of $N strides)"
  sleep 0.1
done
rc=0
wait "$STREAM_PID" || rc=$?
STREAM_PID=""
for _ in $(seq 50); do kill -0 "$FEED_PID" 2>/dev/null || break; sleep 0.1; done
kill "$FEED_PID" 2>/dev/null || true
wait "$FEED_PID" 2>/dev/null || true
FEED_PID=""
[[ $rc -eq 0 ]] || fail "stream exited with status $rc"
ok "stream exited by itself (status 0) within $((SECONDS - start + 1)) s of the first burst"

step "4. check the recognitions"
grep -qF "strides recognised" stream.err || fail "no stream summary on stderr"
grep -q "; line skipped" stream.err && fail "stream reported bad lines although every line was valid ('\\r\\n' endings must be accepted)"
grep -qF ", $N strides recognised, 0 bad lines skipped" stream.err || fail "stream summary: $(tail -n 1 stream.err)"
ok "stderr: $(tail -n 1 stream.err)"
"$PY" - out.jsonl "$N" "$SURF" <<'EOF' || fail "JSON recognitions check"
import json, math, sys
path, n, surf = sys.argv[1], int(sys.argv[2]), sys.argv[3]
recs = [json.loads(l) for l in open(path)]
assert len(recs) == n, f"{len(recs)} JSON lines, expected {n}"
for i, r in enumerate(recs, start=1):
    assert r["stride"] == i, f"stride numbering: {r['stride']} at {i}"
    p = r["probabilities"]
    assert len(p) == 5 and math.isclose(sum(p.values()), 1.0, abs_tol=2e-3), f"stride {i}: probabilities {p}"
    assert p[r["label"]] == max(p.values()), f"stride {i}: label {r['label']} is not the most probable"
    assert 38 <= r["stride_samples"] <= 152, f"stride {i}: stride_samples {r['stride_samples']}"
lines = [r["line"] for r in recs]
assert lines == sorted(lines) and len(set(lines)) == n, f"line numbers not increasing: {lines}"
correct = sum(r["label"] == surf for r in recs)
labels = {}
for r in recs:
    labels[r["label"]] = labels.get(r["label"], 0) + 1
print(f"   {n} strides, lines {lines[0]}..{lines[-1]}, labels {labels}")
assert correct * 4 >= n * 3, f"only {correct}/{n} strides labelled {surf}"
EOF
ok "$N JSON lines, probabilities sum to 1, majority labelled $SURF"

echo
echo "PASS: stream_pty_test.sh"
