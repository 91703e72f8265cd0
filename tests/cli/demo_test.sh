#!/usr/bin/env bash
# `underfoot demo` (the README's main job, scripts/demo.sh): every file it names is written, its
# evaluation is the method's (the same JSON as `evaluate` on the same walk), and its stream is the
# user's flow: the model it trains is `train --recipe foot_force_strides` on the training walks, and
# stream.jsonl holds exactly what `underfoot stream -m feet.model -i FILE` writes for each test walk
# (latency aside), with the accuracy it prints counted from those lines.
# Usage: bash tests/cli/demo_test.sh <path-to-underfoot> <repo-root>
set -euo pipefail
export LC_ALL=C
U=$(realpath "$1")
ROOT="$(cd "$2" && pwd)"
PY=/usr/bin/python3
source "$ROOT/tests/cli/lib.sh"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"

"$U" demo --out-dir out --seed 3 >demo.txt 2>demo.err ||
  { cat demo.err >&2; fail "demo exited non-zero"; }
for f in walk.csv evaluation.json report.html feet.model stream.jsonl; do
  [[ -s out/$f ]] || fail "demo did not write out/$f"
done
[[ $(ls out/walks/train | wc -l) -eq 5 && $(ls out/walks/test | wc -l) -eq 5 ]] || fail "expected 5 surfaces per split"
grep -q "^== 4. stream the test walks" demo.txt || fail "no stream step in the demo's output"

# The evaluation is the method's on the same walk.
"$U" -q evaluate --input out/walk.csv --seed 3 --json eval.json --html '' >/dev/null 2>&1 ||
  fail "evaluate --input out/walk.csv failed"
"$PY" - out/evaluation.json eval.json <<'EOF' || fail "the demo's evaluation differs from evaluate's"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
for j in (a, b):
    j.pop('source', None)
    j.get('recipe', {}).pop('source', None)
assert a == b, 'the demo evaluation differs from evaluate on the same walk'
EOF

# The model is the preset trained on the training walks: the same command's model streams the test
# walks to exactly the demo's stream.jsonl, and the accuracy the demo prints is counted from it.
"$U" -q train --recipe foot_force_strides --data out/walks/train -o cli.model >/dev/null
for f in out/walks/test/*/walk_01.csv; do
  s=$(basename "$(dirname "$f")")
  "$U" -q stream -m cli.model -i "$f" >"cli_$s.jsonl"
done
"$PY" - out/stream.jsonl demo.txt out/walks/test/*/walk_01.csv <<'EOF' || fail "the demo's stream differs"
import json, os, re, sys
def lines(p):
    out = []
    for line in open(p):
        r = json.loads(line)
        r.pop('latency_us', None)
        out.append(r)
    return out
demo, cli, correct = lines(sys.argv[1]), [], 0
for f in sys.argv[3:]:
    surface = os.path.basename(os.path.dirname(f))
    rows = lines(f'cli_{surface}.jsonl')
    cli += rows
    correct += sum(1 for r in rows if r.get('label') == surface)
assert len(demo) > 20 and demo == cli, f'stream.jsonl: {len(demo)} lines, stream -m: {len(cli)}; not the same'
m = re.search(r'(\d+) strides recognised on the 5 test walks, ([\d.]+) % correct', open(sys.argv[2]).read())
n = sum(1 for r in demo if 'window' in r)
assert m and int(m.group(1)) == n, f'printed {m and m.group(1)} strides, the lines hold {n}'
assert m.group(2) == f'{100.0 * correct / n:.1f}', f'printed {m.group(2)} % correct, the lines say {100.0 * correct / n:.1f}'
print(f'   {n} strides, {m.group(2)} % correct')
EOF
echo "demo: files written, evaluation = evaluate's, stream.jsonl = stream -m of the preset trained on the training walks"
