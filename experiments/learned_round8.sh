#!/usr/bin/env bash
# Issue 11, round 8: the image path. Rounds 6-7 left the leave-target-out Piper LoRA at 25-29/50
# held-out red-cube episodes, failing at the placement (3-6 cm from the plate centre, tolerance
# 3 cm) with 64 x 64 images cut into 16 x 16 patches (4 x 4 tokens per camera). Here round 6's
# recipe is re-run unchanged (its data, re-collected deterministically into runs/demos/r6; its
# 4000-step pretraining; its LoRA fine-tune on the 50 red-cube demonstrations 5000-5049 with
# `--norm-stats merge`; the base alone on 20 and the LoRA on the 50 held-out seeds 100-149 and 20
# own layouts) with only the image path changed, one variant per folder $ROOT/<variant>:
#
#   px64      round 6's image path (--image-size 64 --patch-size 16): the baseline, today's code
#   px96      --image-size 96 --patch-size 16: 6 x 6 tokens per camera (1.5x the pixels per side)
#   stem      64 / 16 + --stem-width 32: the convolutional hMLP stem before the patch projection
#   px96stem  96 / 16 + --stem-width 32
#
# The new-scene expert check of round 6 is not re-run: its committed result (r6/expert_check.tsv)
# is copied, so every variant pretrains on the same scenes as round 6. Each variant is one
# `experiments/learned_round6.sh` run (resumable; CPU seconds per stage in <variant>/cpu.tsv).
# Run the variants side by side on separate cores, each single-threaded (taskset), e.g.:
#
#   experiments/learned_round8.sh collect                       # the demonstrations, once
#   taskset -c 0 experiments/learned_round8.sh px96 &
#   taskset -c 1 experiments/learned_round8.sh px64 stem &
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=${ROOT:-runs/learned/r8}
DEMOS=${DEMOS:-runs/demos/r6}
export FT_DATA=${FT_DATA:-runs/demos/piper_clean}
PAD=--resize-with-pad
for v in "$@"; do
  case $v in
    collect) flags=""; stop=collect ;;
    px64) flags="--image-size 64 --patch-size 16 $PAD"; stop="" ;;
    px96) flags="--image-size 96 --patch-size 16 $PAD"; stop="" ;;
    stem) flags="--image-size 64 --patch-size 16 $PAD --stem-width 32"; stop="" ;;
    px96stem) flags="--image-size 96 --patch-size 16 $PAD --stem-width 32"; stop="" ;;
    *) echo "unknown variant $v (collect px64 px96 stem px96stem)"; exit 1 ;;
  esac
  out=$ROOT/$v
  mkdir -p "$out"
  [ -f "$out/expert_check.tsv" ] || cp runs/learned/r6/expert_check.tsv "$out/"
  OUT=$out DEMOS=$DEMOS PRE_FLAGS="${flags:-unused}" VARIANTS=lora FLOOR=0 STOP_AFTER=$stop \
      experiments/learned_round6.sh 2>&1 | tee -a "$out/log.txt"
done
