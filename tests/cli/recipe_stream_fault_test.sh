#!/usr/bin/env bash
# `underfoot stream` with a recipe model (BorealTC: a 6.5 Hz wheel stream and a 100 Hz IMU stream) as
# a service under faults, through two socat pty pairs: recorded runs concatenated, sent at full speed
# in bursts, 1 % of the bytes damaged, the wheel pty unplugged and replugged in the middle; exact
# health counters against a model of the bytes sent. The work is in recipe_stream_fault_test.py.
# Usage: bash tests/cli/recipe_stream_fault_test.sh <path-to-underfoot> <repo-root> [options]
# Exit 77 (skip) when socat is not installed or ../shared/data is not beside the repository.
set -euo pipefail

[[ $# -ge 2 ]] || { echo "usage: $0 <path-to-underfoot> <repo-root> [options]" >&2; exit 2; }
U=$(realpath "$1")
ROOT=$(realpath "$2")
shift 2
[[ -x $U ]] || { echo "FAIL: $U is not an executable" >&2; exit 1; }
if ! command -v socat >/dev/null 2>&1; then
  echo "SKIP: socat is not installed (Debian package 'socat'); cannot create a pseudo-terminal pair"
  exit 77
fi
if [[ ! -d $ROOT/../shared/data/borealtc_husky ]]; then
  echo "SKIP: $ROOT/../shared/data/borealtc_husky is missing (CI puts ../shared beside the clone)"
  exit 77
fi
PY=/usr/bin/python3
[[ -x $PY ]] || { echo "FAIL: $PY (Debian's python3) is required" >&2; exit 1; }
export LC_ALL=C
exec "$PY" "$(dirname "$(realpath "$0")")/recipe_stream_fault_test.py" "$U" "$ROOT" "$@"
