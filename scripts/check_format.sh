#!/usr/bin/env bash
# Fails when a tracked C/C++ file differs from the repository's .clang-format (clang-format 14, the
# Debian 12 version): prints each file and the first lines of its diff. Fix with
#   git ls-files -z '*.c' '*.cc' '*.cpp' '*.h' '*.hpp' | xargs -0 clang-format-14 -i
set -euo pipefail
cd "$(dirname "$0")/.."
bad=0
while IFS= read -r -d '' f; do
  if ! clang-format-14 --style=file "$f" | cmp -s - "$f"; then
    echo "check_format: $f differs from .clang-format:"
    clang-format-14 --style=file "$f" | diff -u "$f" - | sed -n '3,14p' || true
    bad=$((bad + 1))
  fi
done < <(git ls-files -z '*.c' '*.cc' '*.cpp' '*.h' '*.hpp')
if [ "$bad" -ne 0 ]; then
  echo "check_format: $bad file(s) not formatted (clang-format-14 -i them)"
  exit 1
fi
echo "check_format: $(git ls-files '*.c' '*.cc' '*.cpp' '*.h' '*.hpp' | wc -l) files formatted"
