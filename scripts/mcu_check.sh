#!/usr/bin/env bash
# The microcontroller check (issue 7, docs/mcu.md), run by scripts/test.sh:
#  1. simulates data and trains the three exported models with the host build (foot_force,
#     impact_pad --quick, wheel_energy --quick), exports them with `underfoot export` for
#     cortex-m4 and cortex-m0plus (the impact-pad forest also in int16), each with a test input
#     and the host's outputs on it, plus the emlearn-size reference forest and the skin-vibration
#     texture SVM (a classifier file);
#  2. builds the firmware for the host (native, from the same sources), for Cortex-M4F and for
#     Cortex-M0+ (arm-none-eabi, -Os, no exceptions/RTTI, newlib-nano, --gc-sections; an image
#     that links a heap allocator fails the build);
#  3. runs every image under qemu-system-arm (mps2-an386 for the M4, mps2-an385 for the M0+
#     image) and compares it with the host: identical labels, probabilities within 1e-5;
#  4. measures flash and RAM (arm-none-eabi-size, firmware minus its empty baseline), enforces the
#     budgets (foot-force on Cortex-M4F: 8 KB flash, 1 KB RAM) and writes the size table;
#  5. counts instructions per call with callgrind on the host images.
# Results: <out>/report.md and <out>/report.json.
#
#   scripts/mcu_check.sh [host build dir (default build/release)] [out dir (default build/mcu)]
set -euo pipefail
cd "$(dirname "$0")/.."
host=${1:-build/release}
out=${2:-build/mcu}
U=$host/underfoot
ref=$host/bench/underfoot_mcu_forest_reference
svm_ref=$host/bench/underfoot_mcu_svm_reference
for tool in "$U" "$ref" "$svm_ref"; do
  [[ -x $tool ]] || { echo "mcu_check: $tool is missing (build the host preset with benchmarks first)" >&2; exit 2; }
done
work=$out/work
gen=$out/gen
rm -rf "$gen" "$out/run"
mkdir -p "$work" "$gen" "$out/run"

echo "== 1. train and export =="
"$U" -q simulate foot_force -o "$work/walk.csv"
"$U" -q train --setup foot_force -i "$work/walk.csv" -o "$work/foot_force.model"
"$U" -q train --setup impact_pad --quick -o "$work/impact_pad.model"
"$U" -q simulate impact_pad --impacts 10 -o "$work/impact_session.csv"
"$U" -q train --setup wheel_energy --quick -o "$work/wheel_energy.model"
"$U" -q simulate wheel_energy -o "$work/wheel_session.csv"
"$svm_ref" "$work"
for target in cortex-m4 cortex-m0plus; do
  g=$gen/$target
  # foot_force: the first 40000 samples (walks on three of the five surfaces) keep the image small.
  "$U" export -m "$work/foot_force.model" --target "$target" -o "$g/foot_force/model.h" --input "$work/walk.csv" \
    --max-input 40000 --input-out "$g/foot_force/input.h" --host-out "$g/foot_force/host.txt"
  "$U" export -m "$work/impact_pad.model" --target "$target" -o "$g/impact_pad/model.h" --input "$work/impact_session.csv" \
    --input-out "$g/impact_pad/input.h" --host-out "$g/impact_pad/host.txt"
  "$U" export -m "$work/impact_pad.model" --target "$target" --fixed-point -o "$g/impact_pad_int16/model.h" \
    --input "$work/impact_session.csv" --input-out "$g/impact_pad_int16/input.h" --host-out "$g/impact_pad_int16/host.txt"
  "$U" export -m "$work/wheel_energy.model" --target "$target" -o "$g/wheel_energy/model.h" --input "$work/wheel_session.csv" \
    --input-out "$g/wheel_energy/input.h" --host-out "$g/wheel_energy/host.txt"
  "$U" export -m "$work/svm.model" --target "$target" -o "$g/svm/model.h" --input "$work/svm_rows.csv" \
    --input-out "$g/svm/input.h" --host-out "$g/svm/host.txt"
  "$ref" "$g" "$target"
done
# A recipe model (issue 21), when the BorealTC recordings are beside the clone: the full view
# (wheel + IMU, 138 features, a 20-tree forest) on a run with both streams, for both targets
# with the STM32F4-class budget; and the wheel-only view over the whole MIXED run on the M4,
# whose labels must be predict's.
D=../shared/data/borealtc_husky
kinds=(foot_force impact_pad impact_pad_int16 wheel_energy forest10 forest10_int16 svm recipe_feet)
# The foot-force preset (recipes/foot_force_strides.toml: strides, descriptor curves) with the
# method's online recognizer: the fused vote of one kNN per descriptor (knn_vote), k = 1 against
# one mean pattern per surface (references = "class_means"), float32 (precision = "float"),
# trained on the simulated walks; one walk through both targets.
"$U" -q simulate foot_force --dataset "$work/walks"
"$U" recipes --show foot_force_strides | tail -n +3 |
  sed 's/^type = "knn"$/type = "knn_vote"/; s/^k = 3$/k = 1\nreferences = "class_means"/' >"$work/feet_vote.toml"
grep -q '^type = "knn_vote"$' "$work/feet_vote.toml" && grep -q '^precision = "float"' "$work/feet_vote.toml" &&
  grep -q '^references = "class_means"$' "$work/feet_vote.toml" ||
  { echo "mcu_check: the preset's [model] is not a float32 knn_vote against class means" >&2; exit 1; }
"$U" -q train --recipe "$work/feet_vote.toml" --data "$work/walks" -o "$work/recipe_feet.model" >/dev/null
for target in cortex-m4 cortex-m0plus; do
  "$U" export -m "$work/recipe_feet.model" --target "$target" -o "$gen/$target/recipe_feet/model.h" \
    --input "feet=$work/walks/soft_rough_foam/walk_01.csv" --input-out "$gen/$target/recipe_feet/input.h" \
    --host-out "$gen/$target/recipe_feet/host.txt"
done
if [[ -d $D ]]; then
  "$U" -q train --recipe recipes/borealtc.toml --data "$D" --quick --view full -o "$work/recipe_full.model" >/dev/null
  "$U" -q train --recipe recipes/borealtc.toml --data "$D" --quick --view required -o "$work/recipe_required.model" >/dev/null
  for target in cortex-m4 cortex-m0plus; do
    "$U" export -m "$work/recipe_full.model" --target "$target" -o "$gen/$target/recipe/model.h" \
      --input "wheel=$D/ICE/pro_02.csv,imu=$D/ICE/imu_02.csv" --max-input 3000 \
      --input-out "$gen/$target/recipe/input.h" --host-out "$gen/$target/recipe/host.txt"
  done
  "$U" export -m "$work/recipe_required.model" --target cortex-m4 -o "$gen/cortex-m4/recipe_mixed/model.h" --input "$D/MIXED" \
    --input-out "$gen/cortex-m4/recipe_mixed/input.h" --host-out "$gen/cortex-m4/recipe_mixed/host.txt"
  "$U" -q predict -m "$work/recipe_required.model" -i "$D/MIXED" --json "$work/recipe_mixed_predict.json" >/dev/null
  kinds+=(recipe)
else
  echo "mcu_check: $D is not there: the recipe model's firmware is not checked"
fi

echo "== 2. build: host, cortex-m4, cortex-m0plus =="
cmake --preset firmware-host -DUNDERFOOT_MCU_GEN_DIR="$PWD/$gen/cortex-m4" >/dev/null
cmake --build --preset firmware-host
cmake --preset cortex-m4 -DUNDERFOOT_MCU_GEN_DIR="$PWD/$gen/cortex-m4" >/dev/null
cmake --build --preset cortex-m4
cmake --preset cortex-m0plus -DUNDERFOOT_MCU_GEN_DIR="$PWD/$gen/cortex-m0plus" >/dev/null
cmake --build --preset cortex-m0plus

echo "== 3. run under qemu and compare with the host =="
# The platform first: the same output on the host and on both boards (but the stack depth), and
# exit codes that reach qemu's status.
build/firmware-host/firmware/fw_platform_selftest | grep -v '^stack' >"$out/run/selftest.host.txt"
for target in cortex-m4 cortex-m0plus; do
  scripts/mcu_qemu.sh "$target" build/"$target"/firmware/fw_platform_selftest.elf "$out/run/selftest.$target.txt"
  diff <(grep -v '^stack' "$out/run/selftest.$target.txt") "$out/run/selftest.host.txt" ||
    { echo "mcu_check: the platform self-test prints differently on $target" >&2; exit 1; }
  rc=0
  scripts/mcu_qemu.sh "$target" build/"$target"/firmware/fw_platform_selftest_exit7.elf "$out/run/selftest7.$target.txt" || rc=$?
  [[ $rc -eq 7 ]] || { echo "mcu_check: a firmware exit code 7 came out of qemu on $target as $rc" >&2; exit 1; }
done
echo "platform self-test: identical on host, cortex-m4 and cortex-m0plus; exit codes reach qemu"
for kind in "${kinds[@]}"; do
  build/firmware-host/firmware/fw_"$kind" >"$out/run/$kind.host.txt"
  scripts/mcu_qemu.sh cortex-m4 build/cortex-m4/firmware/fw_"$kind".elf "$out/run/$kind.cortex-m4.txt"
  scripts/mcu_qemu.sh cortex-m0plus build/cortex-m0plus/firmware/fw_"$kind".elf "$out/run/$kind.cortex-m0plus.txt"
  for target in cortex-m4 cortex-m0plus; do
    # The same source on the host: identical labels, probabilities within 1e-5.
    /usr/bin/python3 scripts/mcu_compare.py "$out/run/$kind.$target.txt" "$out/run/$kind.host.txt" --name "$kind: qemu $target vs host build"
  done
  # The library's own host path (double precision, `underfoot export --host-out`).
  if [[ $kind == *_int16 ]]; then
    # int16 fixed point against the float host: the stated bound (docs/mcu.md) is 97 % equal labels.
    /usr/bin/python3 scripts/mcu_compare.py "$out/run/$kind.cortex-m4.txt" "$gen/cortex-m4/$kind/host.txt" \
      --min-label-agreement 0.97 --name "$kind: qemu cortex-m4 vs the float host library"
  else
    /usr/bin/python3 scripts/mcu_compare.py "$out/run/$kind.cortex-m4.txt" "$gen/cortex-m4/$kind/host.txt" \
      --name "$kind: qemu cortex-m4 vs the host library"
  fi
  # Pinned: the firmware's outputs are the golden ones exactly (tests/golden/README.md), but the
  # measured stack depth.
  /usr/bin/python3 tests/golden/golden.py text "firmware_${kind}_cortex-m4" "$out/run/$kind.cortex-m4.txt" --drop "stack "
  /usr/bin/python3 tests/golden/golden.py digest "firmware_${kind}_cortex-m0plus" "$out/run/$kind.cortex-m0plus.txt" --drop "stack "
done

if [[ -f $gen/cortex-m4/recipe_mixed/model.h ]]; then
  # The whole MIXED run on the M4: the host library's lines, and predict's labels and accuracy.
  scripts/mcu_qemu.sh cortex-m4 build/cortex-m4/firmware/fw_recipe_mixed.elf "$out/run/recipe_mixed.cortex-m4.txt"
  /usr/bin/python3 scripts/mcu_compare.py "$out/run/recipe_mixed.cortex-m4.txt" "$gen/cortex-m4/recipe_mixed/host.txt" \
    --name "recipe_mixed: qemu cortex-m4 vs the host library"
  /usr/bin/python3 scripts/mcu_recipe_accuracy.py "$out/run/recipe_mixed.cortex-m4.txt" "$work/recipe_mixed_predict.json" "$out/recipe_mixed.json"
  /usr/bin/python3 tests/golden/golden.py digest firmware_recipe_mixed_cortex-m4 "$out/run/recipe_mixed.cortex-m4.txt" --drop "stack "
fi

echo "== 4. sizes and budgets; 5. instruction counts =="
/usr/bin/python3 scripts/mcu_report.py --out "$out" --gen "$gen" --kinds "${kinds[@]}"
