#!/usr/bin/env bash
# `underfoot learn` (docs/open_set.md, "Learning a new terrain") on the simulated walks: the
# foot-force preset trained without one surface learns it from one walk, recognises it on another
# walk and streams it; `--forget` drops it again; the model file rewritten in place survives a
# kill (SIGKILL, as a power cut) at every step of the write as the old or the new model, never a
# broken one; bad requests are refused naming the problem.
# Usage: bash tests/cli/learn_test.sh <path-to-underfoot> <source-dir>
set -euo pipefail
[[ $# -ge 2 ]] || { echo "usage: $0 <path-to-underfoot> <source-dir>" >&2; exit 2; }
U=$(realpath "$1")
ROOT=$(realpath "$2")
PY=/usr/bin/python3
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
cd "$W"
CHECKS=0
ok() { CHECKS=$((CHECKS + 1)); echo "   ok: $*"; }
fail() { echo "FAIL: $*" >&2; [[ -f err.txt ]] && { echo "--- stderr:" >&2; head -c 2000 err.txt >&2; }; exit 1; }
expect_error() {
  local name=$1 pattern=$2 rc=0; shift 2
  "$@" >out.txt 2>err.txt || rc=$?
  [[ $rc -ne 0 ]] || fail "$name: expected a non-zero exit status, got 0"
  grep -qF -- "$pattern" err.txt || fail "$name: stderr lacks '$pattern' (exit $rc)"
  ok "$name: exit $rc, '$pattern'"
}
NEW=soft_rough_foam

echo "== the preset without $NEW, trained on the simulated walks"
"$U" -q simulate foot_force --dataset walks >/dev/null
grep -v '^# underfoot-checksum\|^sealed' "$ROOT/recipes/foot_force_strides.toml" | sed "s/\"$NEW\", //" >without.toml
grep -q "^classes = .*$NEW" without.toml && fail "the recipe still has $NEW"
"$U" -q train --recipe without.toml --data walks -o m.model >/dev/null
"$U" -q predict -m m.model -i "feet=walks/$NEW/walk_01.csv" --json before.json >/dev/null
"$PY" - before.json <<'PYEOF'
import json, sys
j = json.load(open(sys.argv[1]))
assert j["labelled_windows"] == 0, "a surface the model does not know has no truth"
assert all(0 < w["p_value"] <= 1 for w in j["windows"])
print(f"   {j['unknown_windows']} of {len(j['windows'])} strides of the never-seen surface flagged unknown")
PYEOF
ok "the never-seen surface: no truth, a p-value per stride"

echo "== learn it from one walk, in place"
cp m.model old.model
"$U" learn -m m.model --label "$NEW" -i "feet=walks/$NEW/walk_00.csv" >learn.txt 2>err.txt || fail "learn failed"
cat learn.txt
grep -q "learned class $NEW" learn.txt || fail "no summary"
grep -q "added incrementally (\|refitted on the reservoir" learn.txt || fail "how it learned is not said"
cmp -s m.model old.model && fail "the model file was not rewritten"
cp m.model new.model
"$U" -q predict -m m.model -i "feet=walks/$NEW/walk_01.csv" --json after.json >/dev/null
"$PY" - after.json <<'PYEOF'
import json, sys
j = json.load(open(sys.argv[1]))
assert j["labelled_windows"] == len(j["windows"]) > 10, "the learned class's folder now names the truth"
acc = j["accuracy"]
assert acc >= 0.6, acc
print(f"   the other walk of the learned surface: {100 * acc:.1f} % of {j['labelled_windows']} strides right")
PYEOF
ok "the learned surface is recognised on a walk it did not learn from"
"$U" -q stream -m m.model -i "walks/$NEW/walk_01.csv" >s.jsonl
"$PY" - after.json s.jsonl <<'PYEOF'
import json, sys
p = json.load(open(sys.argv[1]))["windows"]
s = [json.loads(l) for l in open(sys.argv[2]) if l.startswith('{"window"')]
assert [w["label"] for w in p] == [w["label"] for w in s], "stream and predict differ"
assert [w["p_value"] for w in p] == [w["p_value"] for w in s]
PYEOF
ok "stream gives predict's labels and p-values on the learned model"

echo "== killed at every step of rewriting the model"
seen_old=0; seen_new=0
for step in 1 2 3 4 5 6 7; do
  cp old.model m.model
  rc=0
  UNDERFOOT_TEST_KILL_AT_WRITE_STEP=$step "$U" -q learn -m m.model --label "$NEW" -i "feet=walks/$NEW/walk_00.csv" \
    >/dev/null 2>err.txt || rc=$?
  if cmp -s m.model old.model; then
    state=old; seen_old=$((seen_old + 1))
  elif cmp -s m.model new.model; then
    state=new; seen_new=$((seen_new + 1))
  else
    fail "step $step (exit $rc): m.model is neither the old nor the new model"
  fi
  "$U" -q predict -m m.model -i "feet=walks/$NEW/walk_01.csv" >/dev/null 2>err.txt || fail "step $step: the model left does not load"
  echo "   step $step: exit $rc, the $state model"
  if [[ $step -le 6 ]]; then
    [[ $rc -eq 137 ]] || fail "step $step: the test hook did not kill the writer (exit $rc)"
  else
    [[ $rc -eq 0 && $state == new ]] || fail "step $step: an uninterrupted learn must leave the new model"
  fi
  rm -f .m.model.tmp-*
done
[[ $seen_old -eq 4 && $seen_new -eq 3 ]] || fail "old/new after the kills: $seen_old/$seen_new, expected 4/3"
ok "killed at each of the 6 write steps: the old model before the rename, the new one after, both loadable"

echo "== forget it"
cp new.model m.model
"$U" learn -m m.model --forget "$NEW" -o forgot.model >forget.txt 2>err.txt || fail "forget failed"
grep -q "forgot class $NEW" forget.txt || fail "no summary of the forget"
"$U" -q predict -m forgot.model -i "feet=walks/$NEW/walk_01.csv" --json forgot.json >/dev/null
"$PY" - forgot.json <<'PYEOF'
import json, sys
j = json.load(open(sys.argv[1]))
assert j["labelled_windows"] == 0 and all(w["label"] != "soft_rough_foam" for w in j["windows"])
PYEOF
cmp -s m.model new.model || fail "-o must leave -m alone"
ok "forgotten: never predicted, no truth; -o left the learned model as it was"

echo "== refusals"
expect_error "a class it has" "the model has that class already" "$U" learn -m m.model --label "$NEW" -i "feet=walks/$NEW/walk_00.csv"
expect_error "a recipe class" "one of the recipe's own classes" "$U" learn -m m.model --forget hard_smooth_wood
expect_error "no such class" "has no class" "$U" learn -m m.model --forget gravel
expect_error "a bad name" "only letters, digits" "$U" learn -m m.model --label 'a,b' -i "feet=walks/$NEW/walk_00.csv"
expect_error "label and forget" "either --label NAME" "$U" learn -m m.model --label x --forget "$NEW"
expect_error "no recording" "needs the recording" "$U" learn -m m.model --label gravel
expect_error "not a model file" "not an Underfoot model file" "$U" learn -m /dev/null --label gravel -i x
cmp -s m.model new.model || fail "a refused learn changed the model"
ok "the model is unchanged after every refusal"
echo "PASS ($CHECKS checks)"
