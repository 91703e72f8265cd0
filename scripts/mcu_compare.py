#!/usr/bin/python3
"""Compares two output files of the microcontroller firmware format (docs/mcu.md).

  mcu_compare.py A B [--tol 1e-5] [--min-label-agreement F] [--name NAME]

Event lines ("stride", "impact", "sample", "row", "window") are matched in order by their first two tokens
(kind and number). Every other "key value" pair must agree exactly (labels, sample indices), and
every float field (8 hex digits after "p", "m" or "s") within --tol absolutely. With
--min-label-agreement F (a fraction), labels may differ on up to 1 - F of the events (a fixed-point
model against the float host) and probabilities are not compared; the agreement is printed.
"model", "stack" and "checksum" lines are information, not compared. Exits 1 on any mismatch,
naming the first line.
"""
import argparse
import struct
import sys

EVENTS = ("stride", "impact", "sample", "row", "window")
FLOAT_TAGS = ("p", "m", "s")


def parse(path):
    events, done = [], None
    with open(path, encoding="ascii", errors="replace") as f:
        for number, line in enumerate(f, 1):
            tokens = line.split()
            if not tokens:
                continue
            if tokens[0] == "done":
                done = int(tokens[1])
            elif tokens[0] == "error":
                sys.exit(f"{path}:{number}: the firmware reported: {line.strip()}")
            elif tokens[0] in EVENTS:
                events.append((number, tokens))
    if done is None:
        sys.exit(f"{path}: no 'done' line: the run did not finish")
    return events, done


KEYS = ("sample", "label", "memory", "view", "smoothed") + FLOAT_TAGS


def fields(tokens):
    """{key: [values]} of an event line: after "p" / "m" floats (8 hex digits), else integers."""
    out, key = {}, None
    for t in tokens[2:]:
        if t in KEYS:
            key = t
            out[key] = []
        elif key is None:
            raise ValueError(f"value '{t}' before any key")
        elif key in FLOAT_TAGS:
            out[key].append(struct.unpack(">f", bytes.fromhex(t))[0])
        else:
            out[key].append(int(t))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--tol", type=float, default=1e-5)
    ap.add_argument("--min-label-agreement", type=float, default=None)
    ap.add_argument("--name", default="")
    args = ap.parse_args()
    ea, da = parse(args.a)
    eb, db = parse(args.b)
    name = args.name or f"{args.a} vs {args.b}"
    if da != db or len(ea) != len(eb):
        sys.exit(f"{name}: {len(ea)} events (done {da}) against {len(eb)} (done {db})")
    if not ea:
        sys.exit(f"{name}: no events to compare")
    worst, same_labels = 0.0, 0
    for (la, ta), (lb, tb) in zip(ea, eb):
        where = f"{args.a}:{la} / {args.b}:{lb}"
        if ta[:2] != tb[:2]:
            sys.exit(f"{name}: {where}: event '{' '.join(ta[:2])}' against '{' '.join(tb[:2])}'")
        fa, fb = fields(ta), fields(tb)
        if fa.keys() != fb.keys():
            sys.exit(f"{name}: {where}: fields {sorted(fa)} against {sorted(fb)}")
        labels_equal = all(fa[k] == fb[k] for k in fa if k not in FLOAT_TAGS)
        same_labels += labels_equal
        if args.min_label_agreement is not None:
            continue
        if not labels_equal:
            sys.exit(f"{name}: {where}: {' '.join(ta)}  against  {' '.join(tb)}")
        for k in FLOAT_TAGS:
            for x, y in zip(fa.get(k, []), fb.get(k, [])):
                worst = max(worst, abs(x - y))
                if abs(x - y) > args.tol:
                    sys.exit(f"{name}: {where}: {k} differs by {abs(x - y):.3g} > {args.tol:g}")
    agreement = same_labels / len(ea)
    if args.min_label_agreement is not None:
        print(f"{name}: {len(ea)} events, labels equal on {same_labels} ({100 * agreement:.2f} %)")
        if agreement < args.min_label_agreement:
            sys.exit(f"{name}: label agreement {100 * agreement:.2f} % is below the stated {100 * args.min_label_agreement:.2f} %")
    else:
        print(f"{name}: {len(ea)} events, identical labels, largest probability difference {worst:.3g} (<= {args.tol:g})")


if __name__ == "__main__":
    main()
