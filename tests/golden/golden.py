#!/usr/bin/python3
"""Golden results: a command's output compared, exactly, with the copy kept in tests/golden/.

The golden files were captured before the pipelines moved onto shared blocks (issue 22), so that
every number the restructuring could change is pinned: each setup's --quick evaluation, the
BorealTC and HapMat evaluations and the firmware's outputs. The tests that already produce these
outputs (tests/cli/*_test.sh, scripts/mcu_check.sh) call this script on them; it costs no extra run.

    golden.py json   NAME ACTUAL.json [--replace TEXT=PLACEHOLDER ...]
    golden.py text   NAME ACTUAL.txt  [--replace TEXT=PLACEHOLDER ...] [--drop PREFIX ...]
    golden.py digest NAME ACTUAL.txt  [--replace TEXT=PLACEHOLDER ...] [--drop PREFIX ...]

`json`: the JSON without its volatile keys (wall times, dates, the version, thread counts: VOLATILE
below), with each --replace applied to every string (temporary folders, the data folder), is
compared value by value, every float bit for bit, with tests/golden/NAME.json. `text`: the file's
lines, with the replacements and without the lines starting with a --drop PREFIX (a measured stack
depth, say), against tests/golden/NAME.txt. `digest`: the same text's SHA-256 and line count
against tests/golden/NAME.sha256, for outputs too large to keep (a differing digest names no line:
rerun the command of the golden's producer and compare the text by hand).

UNDERFOOT_GOLDEN_UPDATE=1 writes the golden file instead of comparing (and says so): a change of a
golden file is a change of results, to be named and explained in the commit that makes it.
Exit status 0 equal (or updated), 1 different (the first differences are printed), 2 misuse.
"""
import hashlib
import json
import os
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent
# Keys whose values change from run to run without any result changing.
VOLATILE = {"seconds", "wall_s", "elapsed_s", "cpu_s", "date", "version", "underfoot_version",
            "threads", "timing", "timings", "machine", "fit_s", "fit_seconds", "timing_s",
            "extraction_us_per_impact"}
MAX_SHOWN = 20


def usage(msg):
    print(f"golden.py: {msg}\n{__doc__}", file=sys.stderr)
    sys.exit(2)


def replace_all(s, pairs):
    for old, new in pairs:
        s = s.replace(old, new)
    return s


def canonical(v, pairs):
    if isinstance(v, dict):
        return {k: canonical(x, pairs) for k, x in v.items() if k not in VOLATILE}
    if isinstance(v, list):
        return [canonical(x, pairs) for x in v]
    if isinstance(v, str):
        return replace_all(v, pairs)
    return v


def same(a, b):
    """Exact equality; floats bit for bit (NaN equals NaN, -0.0 differs from 0.0)."""
    if isinstance(a, float) or isinstance(b, float):
        return type(a) is type(b) and (a == b and str(a) == str(b) or (a != a and b != b))
    return type(a) is type(b) and a == b


def differences(want, got, path, out):
    if len(out) >= MAX_SHOWN:
        return
    if isinstance(want, dict) and isinstance(got, dict):
        for k in want:
            if k not in got:
                out.append(f"{path}.{k}: missing (golden {json.dumps(want[k])[:80]})")
            else:
                differences(want[k], got[k], f"{path}.{k}", out)
        for k in got:
            if k not in want:
                out.append(f"{path}.{k}: new (value {json.dumps(got[k])[:80]})")
        return
    if isinstance(want, list) and isinstance(got, list):
        if len(want) != len(got):
            out.append(f"{path}: {len(got)} entries, golden {len(want)}")
        for i, (w, g) in enumerate(zip(want, got)):
            differences(w, g, f"{path}[{i}]", out)
        return
    if not same(want, got):
        out.append(f"{path}: {json.dumps(got)[:80]}, golden {json.dumps(want)[:80]}")


def main(argv):
    if len(argv) < 3 or argv[0] not in ("json", "text", "digest"):
        usage("expected: json|text|digest NAME ACTUAL [--replace TEXT=PLACEHOLDER ...] [--drop PREFIX ...]")
    kind, name, actual = argv[0], argv[1], pathlib.Path(argv[2])
    pairs, drops = [], []
    rest = argv[3:]
    while rest:
        if rest[0] == "--replace" and len(rest) >= 2 and "=" in rest[1] and not rest[1].startswith("="):
            pairs.append(tuple(rest[1].split("=", 1)))
        elif rest[0] == "--drop" and len(rest) >= 2 and rest[1] and kind != "json":
            drops.append(rest[1])
        else:
            usage(f"unexpected argument {rest[0]!r}")
        rest = rest[2:]
    # The longest text first, so that a folder inside another is replaced as itself.
    pairs.sort(key=lambda p: -len(p[0]))
    if not actual.is_file():
        print(f"golden {name}: {actual} does not exist", file=sys.stderr)
        return 1
    golden = HERE / f"{name}.{ {'json': 'json', 'text': 'txt', 'digest': 'sha256'}[kind] }"
    if kind == "json":
        got = canonical(json.loads(actual.read_text()), pairs)
        got_text = json.dumps(got, indent=1) + "\n"
    else:
        lines = [ln for ln in replace_all(actual.read_text(), pairs).splitlines()
                 if not any(ln.startswith(d) for d in drops)]
        got_text = "".join(ln + "\n" for ln in lines)
        if kind == "digest":
            got_text = f"{hashlib.sha256(got_text.encode()).hexdigest()} {len(lines)} lines\n"
    if os.environ.get("UNDERFOOT_GOLDEN_UPDATE") == "1":
        golden.write_text(got_text)
        print(f"golden {name}: wrote {golden}")
        return 0
    if not golden.is_file():
        print(f"golden {name}: {golden} is missing (UNDERFOOT_GOLDEN_UPDATE=1 writes it)", file=sys.stderr)
        return 1
    if kind == "json":
        want = json.loads(golden.read_text())
        out = []
        differences(want, got, "", out)
    else:
        want_lines, got_lines = golden.read_text().splitlines(), got_text.splitlines()  # text or digest
        out = [f"line {i + 1}: {g[:100]!r}, golden {w[:100]!r}"
               for i, (w, g) in enumerate(zip(want_lines, got_lines)) if w != g][:MAX_SHOWN]
        if len(want_lines) != len(got_lines):
            out.append(f"{len(got_lines)} lines, golden {len(want_lines)}")
    if out:
        print(f"golden {name}: {actual} differs from {golden} (first {len(out)} differences):", file=sys.stderr)
        for line in out:
            print(f"  {line}", file=sys.stderr)
        return 1
    print(f"golden {name}: identical to {golden.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
