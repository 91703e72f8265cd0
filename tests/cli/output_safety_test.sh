#!/usr/bin/env bash
# Outputs are never lost or half-written, and an output that is an input is refused
# (docs/formats.md, "Outputs"; ../shared/ARCHITECTURE.md, "Files, names and bounds"):
#   - the writer killed (SIGKILL, as a power cut) at every step of writing a model leaves the old
#     model or the new one, byte for byte, never a part of one;
#   - a file-size limit (ulimit -f) is an error naming the file, and the old model stays;
#   - `train -i same.csv -o same.csv` (also through a symlink or a hard link) and two outputs that
#     are one file are refused before anything is read or written;
#   - `seal` never writes through a planted RECIPE.tmp symlink;
#   - a command whose standard output is full (/dev/full) fails with a message.
# Usage: bash tests/cli/output_safety_test.sh <path-to-underfoot> <source-dir>
set -euo pipefail
[[ $# -ge 2 ]] || { echo "usage: $0 <path-to-underfoot> <source-dir>" >&2; exit 2; }
U=$(realpath "$1")
ROOT=$(realpath "$2")
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
cd "$W"
CHECKS=0
ok() { CHECKS=$((CHECKS + 1)); echo "   ok: $*"; }
fail() { echo "FAIL: $*" >&2; [[ -f err.txt ]] && { echo "--- stderr:" >&2; head -c 2000 err.txt >&2; }; exit 1; }
# expect_error NAME PATTERN CMD...: non-zero exit and PATTERN (fixed string) on stderr.
expect_error() {
  local name=$1 pattern=$2 rc=0; shift 2
  "$@" >out.txt 2>err.txt || rc=$?
  [[ $rc -ne 0 ]] || fail "$name: expected a non-zero exit status, got 0"
  grep -qF -- "$pattern" err.txt || fail "$name: stderr lacks '$pattern' (exit $rc)"
  ok "$name: exit $rc, '$pattern'"
}

"$U" -q simulate -o walk.csv --train-strides 30 --test-strides 10 >/dev/null
"$U" -q train -i walk.csv -o old.model --max-strides 20 --descriptor rms >/dev/null
"$U" -q train -i walk.csv -o new.model --max-strides 20 >/dev/null
cmp -s old.model new.model && fail "the two reference models should differ"

echo "== the writer killed at every step of writing the model"
steps_seen_old=0 steps_seen_new=0
for step in 1 2 3 4 5 6 7; do
  cp old.model m.model
  rc=0
  UNDERFOOT_TEST_KILL_AT_WRITE_STEP=$step "$U" -q train -i walk.csv -o m.model --max-strides 20 >/dev/null 2>err.txt || rc=$?
  if cmp -s m.model old.model; then
    state=old; steps_seen_old=$((steps_seen_old + 1))
  elif cmp -s m.model new.model; then
    state=new; steps_seen_new=$((steps_seen_new + 1))
  else
    fail "step $step (exit $rc): m.model is neither the old nor the new model"
  fi
  # A killed writer may leave its temporary file beside the target; never under the target's name.
  leftovers=$(find . -maxdepth 1 -name '.m.model.tmp-*' | wc -l)
  echo "   step $step: exit $rc, m.model is the $state model, $leftovers temporary file(s) left"
  if [[ $step -le 6 ]]; then
    [[ $rc -eq 137 ]] || fail "step $step: the test hook did not kill the writer (exit $rc)"
  else
    [[ $rc -eq 0 && $state == new && $leftovers -eq 0 ]] || fail "step $step: an uninterrupted write must leave the new model and no temporary file"
  fi
  rm -f .m.model.tmp-*
done
# Killed before the rename (steps 1-4) the old model is there; after it (5, 6) the new one.
[[ $steps_seen_old -eq 4 && $steps_seen_new -eq 3 ]] || fail "old/new after the kills: $steps_seen_old/$steps_seen_new, expected 4/3"
ok "killed at each of the 6 steps: the old model 4 times (before the rename), the new one after it"

echo "== a file-size limit"
cp old.model m.model
rc=0
(ulimit -f 8; "$U" -q train -i walk.csv -o m.model --max-strides 20) >/dev/null 2>err.txt || rc=$?
[[ $rc -eq 1 ]] || fail "ulimit -f 8: expected exit 1, got $rc"
grep -qF "m.model: writing failed: file too large" err.txt || fail "ulimit -f 8: the message does not name the file and the reason"
cmp -s m.model old.model || fail "ulimit -f 8: the old model was damaged"
[[ -z $(find . -maxdepth 1 -name '.m.model.tmp-*') ]] || fail "ulimit -f 8: a temporary file was left"
ok "ulimit -f 8: exit 1, '$(head -c 120 err.txt)', the old model intact, no temporary file"

echo "== an output that is an input"
cp walk.csv same.csv
expect_error "train -i same.csv -o same.csv" "-o 'same.csv' is the same file as the input -i 'same.csv'" \
  "$U" -q train -i same.csv -o same.csv
cmp -s same.csv walk.csv || fail "the recording was changed"
ln -s same.csv alias.csv
ln same.csv hard.csv
expect_error "output through a symlink" "is the same file as the input -i" "$U" -q train -i same.csv -o alias.csv
expect_error "output through a hard link" "is the same file as the input -i" "$U" -q train -i same.csv -o hard.csv
expect_error "evaluate --json onto its input" "--json 'walk.csv' is the same file as the input -i" \
  "$U" -q evaluate -i walk.csv --json walk.csv --html ''
expect_error "two outputs that are one file" "--json 'r.out' and --html './r.out' are the same file" \
  "$U" -q evaluate -i walk.csv --json r.out --html ./r.out
expect_error "export over its model" "is the same file as the input -m" "$U" -q export -m old.model -o old.model
cmp -s same.csv walk.csv || fail "the recording was changed"
[[ ! -e r.out ]] || fail "a refused command wrote an output"
ok "the inputs are unchanged and nothing was written"

echo "== seal and a planted temporary-file symlink"
printf 'precious\n' >victim.txt
cp "$ROOT/recipes/hapmat.toml" r.toml
ln -s victim.txt r.toml.tmp
"$U" -q seal r.toml >/dev/null 2>err.txt || fail "seal of a copy of the shipped HapMat recipe failed"
[[ $(cat victim.txt) == precious ]] || fail "seal wrote through the planted r.toml.tmp symlink"
[[ -L r.toml.tmp ]] || fail "the planted symlink was replaced"
head -1 r.toml | grep -q '^# underfoot-checksum: crc32=' || fail "r.toml was not sealed"
ok "seal left the planted symlink and its target alone"

echo "== standard output full"
expect_error "simulate > /dev/full" "writing to standard output failed: No space left on device" \
  bash -c "\"$U\" -q simulate -o w2.csv --train-strides 5 --test-strides 5 >/dev/full"

echo "$CHECKS passed, 0 failed"
