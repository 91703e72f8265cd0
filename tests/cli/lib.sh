# Shared by the CLI test scripts (source it after setting ROOT and PY).
# fail MESSAGE: print it and stop the test.
fail() { echo "FAIL: $*" >&2; exit 1; }

# check_rendered REPORT [check_report.py options...]: renders an HTML report in headless Chromium
# (tools/check_report.py) with the given --expect-selector / --min-count checks and a screenshot
# beside it; skipped with a note where Chromium or python3-websocket / python3-pil is missing.
check_rendered() {
  local report=$1
  shift
  if [[ -x /usr/bin/chromium ]] && "$PY" -c 'import websocket, PIL' 2>/dev/null; then
    "$PY" "$ROOT/tools/check_report.py" "$report" --screenshot "${report%.html}.png" "$@"
  else
    echo "(chromium or python3-websocket/python3-pil missing: rendering check skipped)"
  fi
}

# golden KIND NAME FILE [TEXT=PLACEHOLDER ...]: FILE compared exactly with tests/golden/NAME.json
# (KIND json) or NAME.txt (KIND text) by tests/golden/golden.py, with the work folder $W, the
# checkout $ROOT and any further TEXT replaced by placeholders. UNDERFOOT_GOLDEN_UPDATE=1 rewrites
# the golden file instead (tests/golden/README.md says when that is right).
golden() {
  local kind=$1 name=$2 file=$3
  shift 3
  local args=(--replace "$W=<work>" --replace "$ROOT=<root>")
  local r
  for r in "$@"; do args+=(--replace "$r"); done
  "$PY" "$ROOT/tests/golden/golden.py" "$kind" "$name" "$file" "${args[@]}" || fail "golden $name: the results changed"
}
