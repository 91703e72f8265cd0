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
