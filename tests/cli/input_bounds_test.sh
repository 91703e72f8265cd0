#!/usr/bin/env bash
# Every input the CLI reads has a bound (docs/formats.md, "Bounds"): an endless input (/dev/zero),
# a file larger than its bound (sparse, so it costs no disk) and a missing file are refused quickly,
# in bounded memory, with a message naming the file and the bound (or the system's reason).
#   tests/cli/input_bounds_test.sh path/to/underfoot
set -uo pipefail
UF=$(realpath "$1")
fail() { echo "FAIL: $*" >&2; exit 1; }
work=$(mktemp -d "${TMPDIR:-/tmp}/uf-input-bounds.XXXXXX")
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1

# 2 GB of address space: the old reader of `evaluate -i /dev/zero` passed 8 GB in a minute. A
# sanitizer build reserves more address space than that just to start: there the bound on memory
# is checked through the peak resident size instead (GNU time), when it is installed.
limit_kb=2000000
use_ulimit=1
if ! (ulimit -v $limit_kb; "$UF" --help >/dev/null 2>&1); then
  use_ulimit=0
  echo "(the binary does not start under ulimit -v $limit_kb, a sanitizer build: peak RSS checked instead)"
fi

# expect_refusal NAME NEEDLE COMMAND...: exits non-zero within 20 s (not killed by the timeout or a
# signal), within the memory bound, and prints NEEDLE.
expect_refusal() {
  local name=$1 needle=$2
  shift 2
  local out rc start elapsed
  start=$(date +%s%N)
  if [ $use_ulimit = 1 ]; then
    out=$( (ulimit -v $limit_kb; timeout 20 "$@") 2>&1)
    rc=$?
  elif [ -x /usr/bin/time ]; then
    out=$(/usr/bin/time -f 'peak-rss-kb %M' timeout 20 "$@" 2>&1)
    rc=$?
    local rss
    rss=$(sed -n 's/^peak-rss-kb //p' <<<"$out" | tail -1)
    [ -n "$rss" ] && [ "$rss" -lt $limit_kb ] || fail "$name: peak resident memory ${rss:-?} kB, expected < $limit_kb kB"
  else
    out=$(timeout 20 "$@" 2>&1)
    rc=$?
  fi
  elapsed=$((($(date +%s%N) - start) / 1000000))
  [ $rc -ne 0 ] || fail "$name: exit 0, expected a refusal: $out"
  [ $rc -ne 124 ] || fail "$name: still running after 20 s (killed by timeout)"
  [ $rc -lt 128 ] || fail "$name: killed by a signal (exit $rc): $out"
  grep -qF -- "$needle" <<<"$out" || fail "$name: expected '$needle' in: $out"
  grep -q "bad_alloc" <<<"$out" && fail "$name: a bare bad_alloc: $out"
  echo "ok   $name (exit $rc, ${elapsed} ms): $(grep -F -- "$needle" <<<"$out" | head -1)"
}

# The issue's example: one endless line.
expect_refusal "evaluate -i /dev/zero" \
  "/dev/zero:1: a line longer than 64 KiB without a line end, the bound for a recording CSV" \
  "$UF" evaluate -i /dev/zero --json '' --html ''
expect_refusal "train -i /dev/zero" "/dev/zero:1: a line longer than 64 KiB" "$UF" train -i /dev/zero -o m.model
expect_refusal "evaluate --recipe /dev/zero" "/dev/zero:1: a line longer than 64 KiB without a line end, the bound for a recipe" \
  "$UF" evaluate --recipe /dev/zero --data . --json '' --html ''
expect_refusal "seal /dev/zero" "the bound for a recipe" "$UF" seal /dev/zero
expect_refusal "stream -m /dev/zero" "/dev/zero: not an Underfoot model file" "$UF" stream -m /dev/zero -i /dev/null
[ -e m.model ] && fail "a refused train left m.model"

# A regular file over its bound is refused from its size, before it is read.
truncate -s 300M big.csv
expect_refusal "evaluate -i (300 MB file)" "big.csv: the file has 314572800 bytes, more than 256 MiB, the bound for a recording CSV" \
  "$UF" evaluate -i big.csv --json '' --html ''
printf 'UNDERFOOT-MODEL 1 foot_force 2 00000000\n{}' >big.model
truncate -s 300M big.model
expect_refusal "export -m (300 MB model)" "big.model: the file has 314572800 bytes, more than 256 MiB, the bound for a model file" \
  "$UF" export -m big.model -o big.hpp
[ -e big.hpp ] && fail "a refused export left big.hpp"

# A FIFO fed forever with short lines: the total bound, not the line bound, stops it.
# (Skipped: 256 MiB of input takes seconds; tests/io/input_file_test.cpp covers it with a small bound.)

# Open failures say why.
expect_refusal "evaluate -i missing.csv" "missing.csv: cannot open: No such file or directory" \
  "$UF" evaluate -i missing.csv --json '' --html ''
expect_refusal "evaluate -i (a folder)" "cannot read: Is a directory" "$UF" evaluate -i . --json '' --html ''
echo "input bounds: all refusals ok"
