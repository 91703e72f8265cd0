#!/usr/bin/python3
"""The recipe firmware's labels on the MIXED run against `underfoot predict --json` (scripts/mcu_check.sh).

  mcu_recipe_accuracy.py FIRMWARE_OUTPUT PREDICT_JSON OUT_JSON

Every window of predict must be in the firmware's output with the same window label and smoothed
label; the accuracy over the labelled windows is then predict's, and is written to OUT_JSON.
Exits 1 naming the first window that differs.
"""
import json
import sys


def main():
    fw_path, predict_path, out_path = sys.argv[1:4]
    fw = {}
    for line in open(fw_path, encoding="ascii", errors="replace"):
        t = line.split()
        if t and t[0] == "window":
            fw[int(t[1])] = (int(t[t.index("label") + 1]), int(t[t.index("smoothed") + 1]))
    p = json.load(open(predict_path))
    classes = list(p["windows"][0]["probabilities"].keys())
    if len(fw) != len(p["windows"]):
        sys.exit(f"{fw_path}: {len(fw)} windows, predict has {len(p['windows'])}")
    n = raw = smooth = 0
    for w in p["windows"]:
        if w["window"] not in fw:
            sys.exit(f"{fw_path}: no window {w['window']}")
        label, smoothed = fw[w["window"]]
        if classes[label] != w["label"] or classes[smoothed] != w["smoothed_label"]:
            sys.exit(f"{fw_path}: window {w['window']}: {classes[label]} / {classes[smoothed]}, predict says {w['label']} / {w['smoothed_label']}")
        if w["truth"] is not None:
            n += 1
            raw += classes[label] == w["truth"]
            smooth += classes[smoothed] == w["truth"]
    if n != p["labelled_windows"] or abs(raw / n - p["accuracy"]) > 1e-12:
        sys.exit(f"accuracy {raw}/{n} differs from predict's {p['accuracy']} on {p['labelled_windows']}")
    result = {"windows": len(fw), "labelled": n, "accuracy": raw / n, "smoothed_accuracy": smooth / n}
    with open(out_path, "w") as f:
        json.dump(result, f, indent=1)
    print(f"recipe_mixed: the firmware under qemu gives predict's labels on all {len(fw)} windows of MIXED: accuracy "
          f"{100 * raw / n:.2f} % ({100 * smooth / n:.2f} % smoothed) on {n} labelled windows, as predict")


if __name__ == "__main__":
    main()
