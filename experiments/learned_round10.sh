#!/usr/bin/env bash
# Issue 11, round 10: three times the pretraining data. Round 5 found that what limits LoRA on a
# leave-target-out base is the frozen base's features (LoRA 40 %, full fine-tuning 74 %), rounds
# 6-8 that its placements end 3-6 cm off, round 7 that more steps on the same 502 episodes barely
# help (4000 -> 5500 steps: 25 -> 28 of 50), round 8 that a larger image or a convolutional stem
# do not either at the same budget. Here round 6's recipe is re-run with every pretraining part
# collected three times as large (the same scenes, seeds and experts; no `piper_red_cube` episode):
# Spatial-style 240 episodes (seeds 1000-), the three other Piper tasks 150 each (from 2000), the
# seven new Piper scenes that pass the expert check 120 each (from 3000), and pretrained for
# PRE_STEPS (default 8000) steps; then round 6's LoRA fine-tune on the same 50 red-cube
# demonstrations, evaluated on the held-out seeds 100-149 and 20 own layouts. One folder per
# variant $ROOT/<variant>:
#
#   x3          64 x 64, 16 px patches (round 6's image path), 8000 steps
#   x3stem      64 x 64 + --stem-width 32 (round 8's stem), 8000 steps
#   x3_16k      x3 pretrained for 16000 steps
#   x6_16k      six times round 6's data (Spatial 480, other Piper 300 each, new scenes 240 each;
#               folder runs/demos/r10x6), 16000 steps
#   (a `stem` suffix on x3_16k / x6_16k adds --stem-width 32)
#
#   experiments/learned_round10.sh collect                  # the x3 demonstrations, once (~3 CPU-min)
#   taskset -c 0 experiments/learned_round10.sh x3 &
#   taskset -c 1 experiments/learned_round10.sh x3stem &
#   experiments/learned_round10.sh collect6                 # the x6 demonstrations (~7 CPU-min)
#   taskset -c 0 experiments/learned_round10.sh x3_16k &
#   taskset -c 1 experiments/learned_round10.sh x6_16k &
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=${ROOT:-runs/learned/r10}
export FT_DATA=${FT_DATA:-runs/demos/piper_clean}
PAD=--resize-with-pad
IMG="--image-size 64 --patch-size 16 $PAD"
for v in "$@"; do
  scale=3; steps=8000; stop=""; flags="$IMG"
  case $v in
    collect) stop=collect ;;
    collect6) scale=6; stop=collect ;;
    x3) ;;
    x3stem) flags="$IMG --stem-width 32" ;;
    x3_16k) steps=16000 ;;
    x3_16kstem) steps=16000; flags="$IMG --stem-width 32" ;;
    x6_16k) scale=6; steps=16000 ;;
    x6_16kstem) scale=6; steps=16000; flags="$IMG --stem-width 32" ;;
    *) echo "unknown variant $v (collect collect6 x3 x3stem x3_16k x3_16kstem x6_16k x6_16kstem)"; exit 1 ;;
  esac
  demos=runs/demos/r10; [ "$scale" = 3 ] || demos=runs/demos/r10x$scale
  out=$ROOT/$v
  mkdir -p "$out"
  [ -f "$out/expert_check.tsv" ] || cp runs/learned/r6/expert_check.tsv "$out/"
  OUT=$out DEMOS=$demos PRE_FLAGS="$flags" VARIANTS=lora FLOOR=0 STOP_AFTER=$stop \
      SPATIAL_EPISODES=$((80 * scale)) PER_TASK=$((50 * scale)) NEW_PER_SCENE=$((40 * scale)) \
      PRE_STEPS=$steps experiments/learned_round6.sh 2>&1 | tee -a "$out/log.txt"
done
