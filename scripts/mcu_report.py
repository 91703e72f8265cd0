#!/usr/bin/python3
"""Sizes, budgets and instruction counts of the firmware images (scripts/mcu_check.sh, docs/mcu.md).

  mcu_report.py --out build/mcu --gen build/mcu/gen --kinds foot_force impact_pad ...

- Flash (text + data) and static RAM (data + bss) of every image with arm-none-eabi-size, minus
  its empty baseline (the same image without the recognition: platform, startup and the input
  buffer), for Cortex-M4F and Cortex-M0+.
- The budgets: foot-force recognition on Cortex-M4F <= 8 KB flash and <= 1 KB RAM; exceeding one
  fails (exit 1).
- The stack high-water mark each image printed under qemu, and the exported state RAM.
- Instructions per call of the recognition entry points, counted by callgrind on the host build,
  with a cycle estimate for a Cortex-M4 at 168 MHz.
Writes <out>/report.md and <out>/report.json and prints the tables.
"""
import argparse
import json
import re
import subprocess
import sys

TARGETS = ("cortex-m4", "cortex-m0plus")
BUDGETS = {("foot_force", "cortex-m4"): (8 * 1024, 1024),
           # The BorealTC full-view recipe model (20 trees) on an STM32F4-class part (issue 21).
           ("recipe", "cortex-m4"): (256 * 1024, 64 * 1024),
           # The foot-force preset with the method's online recognizer (fused vote against one
           # float32 mean pattern per surface) on a small Cortex-M4 part (64 KB flash, 16 KB RAM).
           ("recipe_feet", "cortex-m4"): (64 * 1024, 16 * 1024)}
# emlearn's published figure for 10 trees of depth 10 on 60 features on a Cortex-M4F (bytes).
EMLEARN = {"forest10": 4.6 * 1024, "forest10_int16": 2.2 * 1024}
# Entry points counted per call, and where the number of calls comes from.
ENTRY = {
    "foot_force": [("underfoot_foot_force_step", "samples", "per sample"), ("underfoot_foot_force_recognize", "done", "per stride")],
    "impact_pad": [("underfoot_impact_pad_predict", "done", "per prediction")],
    "impact_pad_int16": [("underfoot_impact_pad_predict", "done", "per prediction")],
    "wheel_energy": [("underfoot_wheel_energy_step", "frames", "per frame")],
    "forest10": [("underfoot_forest_predict", "done", "per prediction")],
    "forest10_int16": [("underfoot_forest_predict", "done", "per prediction")],
    "svm": [("underfoot_svm_predict", "done", "per prediction")],
    "recipe": [("underfoot_recipe_push", "num_samples", "per sample (windows included)"), ("underfoot_recipe_classify", "done", "per window")],
    "recipe_feet": [("underfoot_recipe_push", "num_samples", "per sample (strides included)"), ("underfoot_recipe_classify", "done", "per stride")],
}
MHZ = 168.0


def size(elf):
    out = subprocess.run(["arm-none-eabi-size", "-B", elf], check=True, capture_output=True, text=True).stdout.splitlines()
    text, data, bss = (int(v) for v in out[1].split()[:3])
    return {"flash": text + data, "ram": data + bss}


def header_int(path, name):
    m = re.search(rf"\b{name} = (\d+)", open(path).read())
    if not m:
        sys.exit(f"{path}: no {name}")
    return int(m.group(1))


def output_int(path, key):
    for line in open(path):
        t = line.split()
        if len(t) >= 2 and t[0] == key:
            return int(t[1])
        if t and t[0] == "model" and key == "state_ram":
            return int(t[t.index("state_ram") + 1])
    sys.exit(f"{path}: no '{key}' line")


def callgrind(exe, functions, workdir):
    outfile = f"{workdir}/callgrind.{exe.rsplit('/', 1)[-1]}.out"
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={outfile}", exe], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    text = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", outfile], check=True, capture_output=True, text=True).stdout
    counts = {}
    for line in text.splitlines():
        m = re.match(r"\s*([\d,]+)\s+(?:\([^)]*\)\s+)?(?:\S*:)?(\w+)", line)
        if m and m.group(2) in functions and m.group(2) not in counts:
            counts[m.group(2)] = int(m.group(1).replace(",", ""))
    missing = [f for f in functions if f not in counts]
    if missing:
        sys.exit(f"callgrind: {exe}: no count for {missing}")
    return counts


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--gen", required=True)
    ap.add_argument("--kinds", nargs="+", required=True)
    args = ap.parse_args()
    rows, failures, calls = [], [], []
    for kind in args.kinds:
        for target in TARGETS:
            full = size(f"build/{target}/firmware/fw_{kind}.elf")
            empty = size(f"build/{target}/firmware/fw_{kind}_empty.elf")
            run = f"{args.out}/run/{kind}.{target}.txt"
            model_h = f"{args.gen}/{target}/{kind}/model.h"
            row = {
                "kind": kind, "target": target,
                "flash": full["flash"] - empty["flash"], "ram": full["ram"] - empty["ram"],
                "image_flash": full["flash"], "image_ram": full["ram"],
                "stack": output_int(run, "stack"),
                "state_ram": header_int(model_h, "kStateRamBytes") if "kStateRamBytes" in open(model_h).read() else 0,
            }
            if kind.startswith(("impact_pad", "forest10")):
                row["trees"] = header_int(model_h, "kNumTrees")
                row["nodes"] = header_int(model_h, "kNumNodes")
                row["flash_per_tree"] = row["flash"] / row["trees"]
            budget = BUDGETS.get((kind, target))
            if budget:
                row["budget_flash"], row["budget_ram"] = budget
                if row["flash"] > budget[0] or row["ram"] > budget[1]:
                    failures.append(f"{kind} on {target}: {row['flash']} B flash / {row['ram']} B RAM exceed the budget "
                                    f"{budget[0]} / {budget[1]}")
            rows.append(row)
        exe = f"build/firmware-host/firmware/fw_{kind}"
        counts = callgrind(exe, [f for f, _, _ in ENTRY[kind]], args.out)
        host_out = f"{args.out}/run/{kind}.host.txt"
        input_h = f"{args.gen}/cortex-m4/{kind}/input.h"
        for function, source, unit in ENTRY[kind]:
            if source == "done":
                n = output_int(host_out, "done")
            elif source == "samples":
                n = header_int(input_h, "kSamples")
            elif source == "num_samples":
                n = header_int(input_h, "kNumSamples")
            else:
                n = header_int(input_h, "kFrames")
            per = counts[function] / n
            calls.append({"kind": kind, "function": function, "calls": n, "instructions": counts[function],
                          "per_call": per, "unit": unit.split(" (")[0], "us_at_168mhz": per / MHZ})

    md = ["| firmware | target | flash (B) | static RAM (B) | state RAM (B) | peak stack (B) | budget | image flash / RAM (B) |",
          "|---|---|---:|---:|---:|---:|---|---:|"]
    for r in rows:
        budget = f"<= {r['budget_flash']} / {r['budget_ram']}" if "budget_flash" in r else ""
        md.append(f"| {r['kind']} | {r['target']} | {r['flash']} | {r['ram']} | {r['state_ram']} | {r['stack']} | {budget} | "
                  f"{r['image_flash']} / {r['image_ram']} |")
    md += ["", "| forest | target | trees | internal nodes | flash (B) | flash per tree (B) | emlearn, 10 trees (B) |", "|---|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        if "trees" in r:
            ref = f"{EMLEARN[r['kind']]:.0f}" if r["kind"] in EMLEARN and r["target"] == "cortex-m4" else ""
            md.append(f"| {r['kind']} | {r['target']} | {r['trees']} | {r['nodes']} | {r['flash']} | {r['flash_per_tree']:.0f} | {ref} |")
    md += ["", "| firmware | entry point | calls | host instructions per call | estimate at 168 MHz (us) |", "|---|---|---:|---:|---:|"]
    for c in calls:
        md.append(f"| {c['kind']} | {c['function']} ({c['unit']}) | {c['calls']} | {c['per_call']:.0f} | {c['us_at_168mhz']:.2f} |")
    text = "\n".join(md) + "\n"
    print(text)
    with open(f"{args.out}/report.md", "w") as f:
        f.write(text)
    with open(f"{args.out}/report.json", "w") as f:
        json.dump({"sizes": rows, "instructions": calls}, f, indent=1)
    if failures:
        sys.exit("budget exceeded: " + "; ".join(failures))
    print("budgets held")


if __name__ == "__main__":
    main()
