#!/usr/bin/env python3
"""Counts the live path's decisions in `underfoot stream` outputs of simulated sessions
(`underfoot simulate wheel_energy --trial N`), for the table in docs/wheel_energy_live.md.

Usage: /usr/bin/python3 tools/wheel_energy_live_accuracy.py t8.jsonl t9.jsonl ...
Per file: grass before the identify command (flagged unknown?), grass after the identified event
(recognised as artificial_grass?), known surfaces whose decision window lies on one surface
(right label and not flagged; flagged = false alarm), every known decision (flagged)."""
import json
import sys

totals = {k: [0, 0] for k in ("grass_flagged", "grass_after_ok", "known_right", "known_false_alarm", "known_any_flagged")}
first_flags = []
for path in sys.argv[1:]:
    rows = [json.loads(l) for l in open(path, encoding="utf-8")]
    rec = [r for r in rows if r["type"] == "recognition"]
    t_id = next(r["time_s"] for r in rows if r["type"] == "identify_started")
    t_done = next(r["time_s"] for r in rows if r["type"] == "identified")
    first_grass = min(r["time_s"] for r in rec if r["truth"] == "artificial_grass")
    before = [r for r in rec if r["truth"] == "artificial_grass" and r["time_s"] < t_id]
    after = [r for r in rec if r["truth"] == "artificial_grass" and r["time_s"] > t_done]
    known = [r for r in rec if r["truth"] not in (None, "artificial_grass")]
    pure = [r for r in known if r["window_truth"] == r["truth"]]
    for key, items, good in (("grass_flagged", before, lambda r: r["unknown"]),
                             ("grass_after_ok", after, lambda r: r["decision"] == "artificial_grass"),
                             ("known_right", pure, lambda r: not r["unknown"] and r["label"] == r["truth"]),
                             ("known_false_alarm", pure, lambda r: r["unknown"]),
                             ("known_any_flagged", known, lambda r: r["unknown"])):
        totals[key][0] += sum(1 for r in items if good(r))
        totals[key][1] += len(items)
    flagged = [r["time_s"] for r in before if r["unknown"]]
    if flagged:
        first_flags.append(min(flagged) - first_grass)
for key, (n, d) in totals.items():
    print(f"{key:20} {n}/{d} = {n / d:.2f}" if d else f"{key:20} -")
print("first unknown flag after reaching grass (s): " + ", ".join(f"{x:.2f}" for x in first_flags))
