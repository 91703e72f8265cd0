#!/usr/bin/env bash
# `underfoot stream --framing binary` as a long-running service under faults, through a socat pty
# pair: 10^6 samples in binary frames, paced with bursts, 1 % of the bytes damaged, the pty unplugged
# and replugged in the middle; exact health counters, recognitions on both sides of the reconnect,
# SIGUSR1/SIGTERM and flat resident memory. The work is in stream_fault_test.py (see its docstring).
# Usage: bash tests/cli/stream_fault_test.sh <path-to-underfoot> [stream_fault_test.py options]
# Exit 77 (skip) when socat is not installed.
set -euo pipefail

[[ $# -ge 1 ]] || { echo "usage: $0 <path-to-underfoot> [options]" >&2; exit 2; }
U=$(realpath "$1")
shift
[[ -x $U ]] || { echo "FAIL: $U is not an executable" >&2; exit 1; }
if ! command -v socat >/dev/null 2>&1; then
  echo "SKIP: socat is not installed (Debian package 'socat'); cannot create a pseudo-terminal pair"
  exit 77
fi
PY=/usr/bin/python3
[[ -x $PY ]] || { echo "FAIL: $PY (Debian's python3) is required" >&2; exit 1; }
"$PY" -c 'import numpy' 2>/dev/null || { echo "FAIL: $PY lacks numpy (Debian package 'python3-numpy')" >&2; exit 1; }
export LC_ALL=C
exec "$PY" "$(dirname "$(realpath "$0")")/stream_fault_test.py" "$U" "$@"
