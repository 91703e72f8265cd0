#!/usr/bin/env bash
# Every test: warning-free build (-Werror) with the whole suite, the suite again under ASan+UBSan,
# the microcontroller check (models exported, firmware cross-built for Cortex-M4F and Cortex-M0+
# with heap use refused, run under qemu and compared with the host, size budgets enforced:
# scripts/mcu_check.sh, docs/mcu.md), a quick side-by-side benchmark run whose outputs must
# match numpy/scikit-learn, the stream soak, and each libFuzzer target for 60 s. The Python
# package's tests run in the dev (quick ones) and release (heavy ones: CLI parity, Dask) suites.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
# Every C/C++ file as .clang-format says (clang-format 14).
bash scripts/check_format.sh
jobs=$(nproc)
# ccache (in the presets) keys on paths relative to the checkout, so a fresh clone elsewhere on the
# same machine reuses the objects of an earlier build.
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1
# Every test, benchmark and fuzzer writes its scratch files under one fresh TMPDIR; at the end it
# must be empty (a suite that leaves files behind fills the disk of the machine that runs it).
scratch=$(mktemp -d /tmp/underfoot-test.XXXXXX)
export TMPDIR="$scratch"
trap 'rm -rf "$scratch"' EXIT  # also when a step fails

echo "== dev build + tests =="
cmake --preset dev >/dev/null
cmake --build --preset dev -j"$jobs"
# The layering (docs/architecture.md): no include pointing up, no link pointing up, no cycle.
cmake --graphviz=build/dev/targets.dot build/dev >/dev/null
/usr/bin/python3 scripts/check_layers.py --graphviz build/dev/targets.dot
ctest --preset dev -j"$jobs"

echo "== ASan + UBSan build + tests =="
cmake --preset asan >/dev/null
cmake --build --preset asan -j"$jobs"
ctest --preset asan -j"$jobs"

echo "== release build + benchmark smoke run (outputs checked against numpy / scikit-learn) =="
cmake --preset release >/dev/null
cmake --build --preset release -j"$jobs"
# The heavy end-to-end tests (CTest label "heavy": the simulated impact-pad protocol) run here,
# on the optimised build; the dev and ASan presets leave them out.
ctest --preset release -j"$jobs"
echo "== Python package: installed copy imports and works; binding overhead and descriptor throughput against numpy =="
py_prefix=$(mktemp -d)
cmake --install build/release --component python --prefix "$py_prefix" >/dev/null
(cd "$py_prefix" && PYTHONPATH=$(echo "$py_prefix"/lib/python3*/dist-packages) /usr/bin/python3 -c \
  'import numpy as np, underfoot; X = np.random.default_rng(0).normal(size=(60, 3)); y = (X[:, 0] > 0).astype(int);
assert underfoot.KNNClassifier().fit(X, y).score(X, y) > 0.8; print("installed package OK:", underfoot.__file__)')
rm -rf "$py_prefix"
PYTHONPATH=build/release/python /usr/bin/python3 bench/python_bench.py --quick --out build/release/python_quick.json
echo "== microcontroller: export, firmware for Cortex-M4F / M0+, qemu vs host, size budgets =="
bash scripts/mcu_check.sh build/release build/mcu
/usr/bin/python3 bench/compare_foot_force.py --build-dir build/release --quick --out build/release/foot_force_quick.json
# The impact-pad forest against scikit-learn on one split (plumbing check on a small synthetic matrix).
/usr/bin/python3 bench/compare_impact_pad.py --smoke --build-dir build/release --out build/release/impact_pad_smoke.json
/usr/bin/python3 bench/compare_wheel_energy.py --smoke --build-dir build/release --out build/release/wheel_energy_smoke.json
# The skin-vibration SVM grid search, predict, EM and descriptors against scikit-learn / numpy.
/usr/bin/python3 bench/compare_skin_vibration.py --smoke --build-dir build/release --out build/release/skin_vibration_smoke.json
if [[ -d ../shared/data/borealtc_husky ]]; then
  # The recipe pipeline against the equivalent numpy/scikit-learn pipeline on the same windows:
  # features must agree to 1e-6 relative (the script fails otherwise); timings side by side.
  /usr/bin/python3 bench/compare_borealtc.py --build-dir build/release --data ../shared/data/borealtc_husky \
    --recipe recipes/borealtc.toml --quick --out build/release/borealtc_quick.json
else
  echo "(../shared/data/borealtc_husky is missing: BorealTC benchmark skipped)"
fi
# Forests beside emlearn's generated C on the very same scikit-learn forest (issue 26): a quick run
# (~30 s) that checks agreement, not speed: Underfoot equals scikit-learn's own leaves, FastForest
# and the forest as code (train::ForestCode) equal ForestPredictProba bit for bit.
if [[ -f ../shared/peers/emlearn/eml_trees.h ]]; then
  /usr/bin/python3 bench/compare_forest_peers.py --quick --build-dir build/release --peers ../shared/peers
else
  echo "(../shared/peers/emlearn is missing: forest peer benchmark skipped)"
fi
# The stream soak: 10^8 samples through `underfoot stream` at full speed; the running statistics
# must equal the feeder's exact sums within 1e-9 relative and memory must stay flat (docs/stream.md).
echo "== stream soak: 10^8 samples =="
/usr/bin/python3 bench/stream_soak.py --build-dir build/release --out build/release/stream_soak.json
echo "== fuzzing: each target 60 s (docs/fuzzing.md) =="
bash scripts/fuzz.sh 60
echo "== nothing left behind in TMPDIR =="
if [[ -n "$(ls -A "$scratch")" ]]; then
  echo "the suite left files in $scratch (each test must remove its scratch files):" >&2
  ls -A "$scratch" | head -20 >&2
  exit 1
fi
rmdir "$scratch"
echo "TMPDIR empty"
