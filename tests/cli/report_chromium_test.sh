#!/usr/bin/env bash
# The HTML report of `underfoot evaluate` rendered in headless Chromium (tools/check_report.py):
# no console errors, no network requests, a non-blank screenshot, 6 heatmaps x 25 cells and
# 5 curve plots x 5 surfaces. The HTML source and the JSON are cross-checked first.
# Usage: bash tests/cli/report_chromium_test.sh <path-to-underfoot> <path-to-check_report.py>
# Exit 77 (skip) when Chromium or the checker's Debian Python packages are missing.
set -euo pipefail

[[ $# -ge 2 ]] || { echo "usage: $0 <path-to-underfoot> <path-to-check_report.py>" >&2; exit 2; }
U=$(realpath "$1")
CHECK=$(realpath "$2")
[[ -x $U ]] || { echo "FAIL: $U is not an executable" >&2; exit 1; }
[[ -f $CHECK ]] || { echo "FAIL: checker $CHECK not found" >&2; exit 1; }
PY=/usr/bin/python3
[[ -x $PY ]] || { echo "SKIP: $PY (Debian's python3) is not installed"; exit 77; }
if [[ ! -x /usr/bin/chromium ]]; then
  echo "SKIP: /usr/bin/chromium is not installed (Debian package 'chromium'); cannot render the report"
  exit 77
fi
if ! "$PY" -c 'import websocket, PIL' 2>/dev/null; then
  echo "SKIP: the checker needs the Debian packages python3-websocket and python3-pil"
  exit 77
fi
export LC_ALL=C

W=$(mktemp -d)
# KEEP_WORK_DIR=1 keeps the work dir (report.html, report.png) for a look at the screenshot.
trap '[[ ${KEEP_WORK_DIR:-0} == 1 ]] && echo "work dir kept: $W" || rm -rf "$W"' EXIT
cd "$W"

step() { echo; echo "== $*"; }
ok() { echo "   ok: $*"; }
fail() { echo "FAIL: $*" >&2; exit 1; }
count() { grep -o -- "$1" "$2" | wc -l; }

step "1. underfoot evaluate --html report.html --json r.json -q (simulated walk)"
"$U" evaluate --html "$W/report.html" --json "$W/r.json" -q >eval.out 2>eval.err || { cat eval.err >&2; fail "evaluate exited non-zero"; }
[[ ! -s eval.err ]] || fail "evaluate -q wrote to stderr: $(head -n 3 eval.err)"
grep -qF "HTML report: $W/report.html" eval.out || fail "evaluate stdout does not name the report"
[[ -s report.html && -s r.json ]] || fail "report.html or r.json missing"
ok "report.html ($(stat -c %s report.html) bytes) and r.json written"

step "2. the HTML source"
n_heat=$(count '<svg class="heatmap"' report.html)
n_rect=$(count '<rect ' report.html)
n_curves=$(count '<svg class="curves"' report.html)
n_poly=$(count '<polyline ' report.html)
[[ $n_heat -eq 6 ]] || fail "$n_heat heatmaps in the HTML, expected 6 (rms, mav, var, wl, fused, online)"
[[ $n_rect -eq 150 ]] || fail "$n_rect <rect> cells in the HTML, expected 6 x 5 x 5 = 150"
[[ $n_curves -eq 5 ]] || fail "$n_curves curve plots in the HTML, expected 5 (rms, mav, var, wl, var_centred)"
[[ $n_poly -eq 25 ]] || fail "$n_poly polylines in the HTML, expected 5 plots x 5 surfaces = 25"
ok "6 heatmaps / 150 cells, 5 curve plots / 25 mean curves"
if grep -Eoq '(src|href)="(https?:)?//' report.html; then fail "the report references external resources: $(grep -Eo '(src|href)="[^"]*"' report.html | head -n 3)"; fi
grep -qF 'Content-Security-Policy' report.html || fail "the report has no Content-Security-Policy"
ok "self-contained: no external src/href, CSP present"
"$PY" - r.json report.html <<'EOF' || fail "HTML numbers do not match the JSON"
import json, re, sys
j = json.load(open(sys.argv[1]))
html = open(sys.argv[2], encoding="utf-8").read()
fused = 100 * j["multiclass"]["fused"]["accuracy"]
m = re.search(r"Fused multi-class accuracy <b>([0-9.]+) %</b>", html)
assert m, "KPI paragraph 'Fused multi-class accuracy <b>...' missing"
assert abs(float(m.group(1)) - fused) < 0.051, f"KPI says {m.group(1)} %, JSON says {fused:.2f} %"
for name in ("rms", "mav", "var", "wl"):
    acc = 100 * j["multiclass"][name]["accuracy"]
    t = re.search(r'<svg class="heatmap"[^>]*aria-label="%s">\s*<text[^>]*>%s — accuracy ([0-9.]+) %%' % (name, name), html)
    assert t, f"heatmap title for {name} missing"
    assert abs(float(t.group(1)) - acc) < 0.051, f"{name} heatmap says {t.group(1)} %, JSON {acc:.2f} %"
for c in j["classes"]:
    assert html.count(f">{c}<") >= 6, f"surface {c} is not labelled in every heatmap"
print(f"   KPI fused {float(m.group(1)):.1f} % = JSON; descriptor heatmap titles match the JSON accuracies")
EOF
ok "KPI and heatmap titles agree with the JSON"

step "3. render in headless Chromium (tools/check_report.py)"
rc=0
"$PY" "$CHECK" "$W/report.html" --screenshot "$W/report.png" \
  --expect-selector 'svg.heatmap rect' --min-count 150 \
  --expect-selector 'svg.curves polyline' --min-count 25 \
  --expect-selector 'svg.curves polygon' --min-count 25 \
  --expect-selector 'table' --min-count 3 \
  --timeout 90 >check.out 2>check.err || rc=$?
cat check.out
[[ -s check.err ]] && sed 's/^/   checker: /' check.err
case $rc in
  0) ;;
  1) fail "check_report.py found problems in the rendered report (see above)" ;;
  *) fail "check_report.py could not carry out the check (exit $rc, see above)" ;;
esac
grep -q ': OK ' check.out || fail "check_report.py exited 0 without its OK summary"
[[ -s report.png ]] || fail "no screenshot written"
read -r width height < <("$PY" -c 'import sys; from PIL import Image; im = Image.open(sys.argv[1]); print(*im.size)' report.png)
((width >= 1000 && height >= 2000)) || fail "screenshot is ${width}x${height}, expected a full page (>= 1000 x 2000)"
ok "rendered cleanly; full-page screenshot ${width}x${height}: $W/report.png (KEEP_WORK_DIR=1 keeps it)"

echo
echo "PASS: report_chromium_test.sh"
