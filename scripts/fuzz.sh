#!/usr/bin/env bash
# Builds the libFuzzer targets (preset fuzz: clang, ASan + UBSan) and runs each for the given
# seconds (default 60) on a copy of its committed seed corpus fuzz/corpus/<target>/, so the
# repository is not modified (docs/fuzzing.md). Fails, naming the target and the saved input, if
# any target finds a crash, a violated invariant, a leak, an out-of-memory (more than 512 MB resident,
# or one allocation over 512 MB) or a timeout; the input
# is kept in build/fuzz/artifacts/<target>/. Prints the executions and the final corpus per target.
#   scripts/fuzz.sh [seconds]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "usage: scripts/fuzz.sh [seconds >= 1]" >&2
  exit 2
fi

cmake --preset fuzz >/dev/null
cmake --build --preset fuzz --target fuzz_all -j"$(nproc)"

bin=build/fuzz/fuzz
artifacts=build/fuzz/artifacts
work=$(mktemp -d "${TMPDIR:-/tmp}/underfoot-fuzz.XXXXXX")
trap 'rm -rf "$work"' EXIT

# target and its -max_len: a little above its largest seed, room for the mutations to grow.
targets=(
  "fuzz_foot_force_csv 8192"
  "fuzz_recipe 20000"
  "fuzz_model_file 40000"
  "fuzz_sample_frames 4096"
  "fuzz_recipe_lines 8192"
  "fuzz_recipe_model 20000"
)

# Memory: every input is at most max_len bytes, so a parser that needs more than this for one is a
# regression (an allocation sized by a count read from the input, docs/formats.md "Bounds"):
# -rss_limit_mb stops the run when the process grows past it, -malloc_limit_mb at the first single
# allocation larger than it. Both are findings, saved like a crash.
rss_mb=512

export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
failed=()
summary=()
for entry in "${targets[@]}"; do
  read -r target max_len <<<"$entry"
  corpus="$work/$target/corpus"
  found="$work/$target/artifacts"
  mkdir -p "$corpus" "$found"
  rm -rf "${artifacts:?}/$target"  # what an earlier run found
  cp fuzz/corpus/"$target"/* "$corpus"/
  seeds=$(find "$corpus" -type f | wc -l)
  dict=()
  [ -f fuzz/"$target".dict ] && dict=(-dict=fuzz/"$target".dict)
  log="$work/$target/log"
  echo "== $target: ${seconds} s from $seeds seeds (-max_len=$max_len)"
  status=0
  "$bin/$target" -max_total_time="$seconds" -rss_limit_mb="$rss_mb" -malloc_limit_mb="$rss_mb" -max_len="$max_len" -timeout=25 \
    -print_final_stats=1 -artifact_prefix="$found/" "${dict[@]}" "$corpus" >"$log" 2>&1 || status=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  files=$(find "$corpus" -type f | wc -l)
  kib=$(( $(find "$corpus" -type f -printf '%s\n' | awk '{s += $1} END {print s + 0}') / 1024 ))
  line=$(printf '%-20s %12s executions, corpus %d -> %d files (%d KiB)' "$target" "${execs:-?}" "$seeds" "$files" "$kib")
  inputs=$(find "$found" -type f | sort)
  if [ "$status" -ne 0 ] || [ -n "$inputs" ]; then
    mkdir -p "$artifacts/$target"
    saved=()
    for f in $inputs; do
      cp "$f" "$artifacts/$target/"
      saved+=("$artifacts/$target/$(basename "$f")")
    done
    cp "$log" "$artifacts/$target/fuzz.log"
    grep -E "ERROR|SUMMARY|invariant violated|what\(\)" "$log" | head -8 || true
    echo "FAILED $target (exit $status): ${saved[*]:-no input saved}; log $artifacts/$target/fuzz.log"
    for f in "${saved[@]}"; do echo "  reproduce: $bin/$target $f"; done
    failed+=("$target")
    line="$line  FAILED"
  fi
  echo "$line"
  summary+=("$line")
done

echo "== fuzzing summary (${seconds} s each)"
printf '%s\n' "${summary[@]}"
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: ${#failed[@]} target(s) failed: ${failed[*]}" >&2
  exit 1
fi
echo "fuzz: all ${#targets[@]} targets ran ${seconds} s without a finding"
