#!/usr/bin/env bash
# The main job on the built-in simulated default: simulate a walk on the five surfaces, evaluate in
# the method's shapes (a)-(d), train the online recognizer, stream the test walks through it, and
# write the JSON result and the HTML report (out/ by default; pass --out-dir DIR to change).
# Also builds the Python package and installs it where /usr/bin/python3 finds it (docs/python.md).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
cmake --preset release >/dev/null
cmake --build --preset release --target underfoot underfoot_python
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
"${sudo_cmd[@]}" cmake --install build/release --component python >/dev/null
echo "Python package: $(/usr/bin/python3 -c 'import underfoot; print(underfoot.__file__)')"
./build/release/underfoot demo "$@"
