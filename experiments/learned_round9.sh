#!/usr/bin/env bash
# Issue 11, round 9: the LoRA fine-tune's length and learning rate. Rounds 6-8 fine-tuned for 1500
# steps at a peak LR of 5e-4 and their LoRA policies solved only 30-40 % of their own 20
# fine-tuning layouts (5000-5019): the fine-tune does not fit its 50 demonstrations. Here one
# round-8 base (BASE, its pretrain/ folder is copied, its CPU seconds carried over into cpu.tsv)
# gets round 6's LoRA fine-tune (--norm-stats merge, ranks 8 / 16, cosine, EMA 0.99) with only the
# steps and the peak LR changed, one folder per variant $ROOT/<variant>:
#
#   ft1500          1500 steps, LR 5e-4 (rounds 6-8's fine-tune; = the base's own r8 row)
#   ft4500          4500 steps, LR 5e-4
#   lr1e3           1500 steps, LR 1e-3
#   ft4500lr1e3     4500 steps, LR 1e-3
#   ft4500lr2e3     4500 steps, LR 2e-3
#   ft1500s1, ft1500s2   ft1500 with training seeds 1 and 2 (the spread over fine-tuning seeds)
#
# Each is evaluated on the 50 held-out seeds 100-149 and 20 of its own layouts (5000-5019).
#   BASE=runs/learned/r8/px96 taskset -c 0 experiments/learned_round9.sh ft4500 lr1e3 &
# (DEMOS: the demonstrations folder the base was pretrained on, for the leave-target-out check
# and pretrain_set.txt; default runs/demos/r6, round 10 bases: DEMOS=runs/demos/r10)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=${ROOT:-runs/learned/r9}
BASE=${BASE:?set BASE to a round-8 variant folder, e.g. runs/learned/r8/px96}
[ -f "$BASE/pretrain/DONE" ] || { echo "$BASE/pretrain is not a finished pretraining"; exit 1; }
export FT_DATA=${FT_DATA:-runs/demos/piper_clean}
for v in "$@"; do
  seed=0
  case $v in
    ft1500) steps=1500; lr=5e-4 ;;
    ft1500s1) steps=1500; lr=5e-4; seed=1 ;;
    ft1500s2) steps=1500; lr=5e-4; seed=2 ;;
    ft4500) steps=4500; lr=5e-4 ;;
    lr1e3) steps=1500; lr=1e-3 ;;
    ft4500lr1e3) steps=4500; lr=1e-3 ;;
    ft4500lr2e3) steps=4500; lr=2e-3 ;;
    *) echo "unknown variant $v (ft1500 ft1500s1 ft1500s2 ft4500 lr1e3 ft4500lr1e3 ft4500lr2e3)"; exit 1 ;;
  esac
  out=$ROOT/$(basename "$BASE")_$v
  mkdir -p "$out"
  if [ ! -d "$out/pretrain" ]; then
    cp -a "$BASE/pretrain" "$out/pretrain.tmp" && mv "$out/pretrain.tmp" "$out/pretrain"
    grep -P '^pretrain\t' "$BASE/cpu.tsv" >> "$out/cpu.tsv"
    echo "$BASE" > "$out/base.txt"
  fi
  [ -f "$out/expert_check.tsv" ] || cp runs/learned/r6/expert_check.tsv "$out/"
  OUT=$out DEMOS=${DEMOS:-runs/demos/r6} VARIANTS=lora FLOOR=0 BASE_EVAL=0 FT_STEPS=$steps FT_LR=$lr FT_SEED=$seed \
      experiments/learned_round6.sh 2>&1 | tee -a "$out/log.txt"
done
