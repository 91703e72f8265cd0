#!/usr/bin/env bash
# The main job on the built-in simulated default: simulate a walk on the five surfaces, evaluate in
# the method's shapes (a)-(d), train the online recognizer, stream the test walks through it, and
# write the JSON result and the HTML report (out/ by default; pass --out-dir DIR to change).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
cmake --preset release >/dev/null
cmake --build --preset release --target underfoot
./build/release/underfoot demo "$@"
