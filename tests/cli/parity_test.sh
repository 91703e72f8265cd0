#!/usr/bin/env bash
# Random forest and Gaussian naive Bayes against scikit-learn on identical features and folds:
# tests/fixtures/borealtc_parity.json holds sklearn's cross-validated accuracies on the features
# and folds `underfoot evaluate --export-windows` wrote for recipes/borealtc.toml (regenerate it
# with tools/borealtc_sklearn_baseline.py --parity-out when the recipe's features change; this
# test refuses a fixture made from other features). Ours must be within 1.5 points: the forest
# against the mean of sklearn's random_state 0..4, naive Bayes against sklearn's GaussianNB.
# Usage: bash tests/cli/parity_test.sh <path-to-underfoot> <repo-root>
set -euo pipefail
[[ $# -ge 2 ]] || { echo "usage: $0 <path-to-underfoot> <repo-root>" >&2; exit 2; }
U=$(realpath "$1")
ROOT=$(realpath "$2")
DATA="$ROOT/../shared/data/borealtc_husky"
if [[ ! -d $DATA ]]; then
  echo "SKIP: $DATA is missing (CI puts ../shared beside the clone)"
  exit 77
fi
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
for m in random_forest gaussian_nb; do
  echo "== underfoot evaluate --model $m"
  "$U" -q evaluate --recipe "$ROOT/recipes/borealtc.toml" --data "$DATA" --model "$m" --json "$W/$m.json" --html '' \
    --export-windows "$W/windows.csv" > /dev/null
done
/usr/bin/python3 - "$ROOT/tests/fixtures/borealtc_parity.json" "$W" <<'PY'
import csv, json, sys
fx = json.load(open(sys.argv[1]))
w = sys.argv[2]
header = next(csv.reader(open(f"{w}/windows.csv")))
ours_features = header[10:]
if fx["feature_names"] != ours_features:
    sys.exit("the parity fixture was made from other features than recipes/borealtc.toml gives now: "
             "regenerate it (tools/borealtc_sklearn_baseline.py --parity-out)")
tol = fx["tolerance_points"]
bad = []
for model, key in (("random_forest", "random_state_mean"), ("gaussian_nb", "accuracy")):
    ours = json.load(open(f"{w}/{model}.json"))["views"]["full"]
    assert ours["windows"] == fx["windows"], (ours["windows"], fx["windows"])
    for p in ("a", "b"):
        a = ours["protocols"][p]["accuracy"]
        s = fx["protocols"][p][model][key]
        d = 100 * (a - s)
        print(f"  {model:14s} ({p}): Underfoot {100*a:.2f} %, scikit-learn {100*s:.2f} % ({key}), {d:+.2f} points")
        if abs(d) > tol:
            bad.append(f"{model} ({p}) differs by {d:+.2f} points")
if bad:
    sys.exit("; ".join(bad))
print("PASS")
PY
