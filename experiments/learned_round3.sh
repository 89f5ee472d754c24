#!/usr/bin/env bash
# Issue 11, round 3: a stronger pretrained base. Round 2's Piper fine-tune failed on its own
# fine-tuning layouts too (3/20 on seeds 5000-5019), and LoRA moved the Piper flow loss only from
# 0.147 to 0.116, so the base is the bottleneck. This pipeline pretrains longer on a larger
# multi-task set: round 2's clean pretraining set (Spatial + Piper, seeds 1000-1039, 40 each) plus
# EXTRA_PIPER more Piper and EXTRA_SPATIAL more Spatial expert demonstrations (seeds from 1040;
# disjoint from the fine-tuning seeds 5000-5049 and the held-out seeds 100-149). Fine-tuning stays
# LoRA on <= 50 demonstrations (round 2's clean sets) and the evaluation 50 held-out episodes.
# CPU seconds (user + sys) of every stage go to $OUT/cpu.tsv. Resumable: finished stages are
# skipped; an interrupted training stage continues from its last checkpoint (bitwise).
#
#   OUT=runs/learned/r3 EXTRA_PIPER=120 EXTRA_SPATIAL=40 PRE_STEPS=5000 FT_STEPS=1500 experiments/learned_round3.sh
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-runs/learned/r3}
TASKS=${TASKS:-piper spatial}
EXTRA_PIPER=${EXTRA_PIPER:-120}
EXTRA_SPATIAL=${EXTRA_SPATIAL:-40}
PRE_DATA=${PRE_DATA:-runs/demos/pretrain_r3_p${EXTRA_PIPER}_s${EXTRA_SPATIAL}}
PRE_STEPS=${PRE_STEPS:-5000}
FT_STEPS=${FT_STEPS:-1500}
EVAL_EPISODES=${EVAL_EPISODES:-50}
PRE_FLAGS=${PRE_FLAGS:---image-size 64 --patch-size 16 --resize-with-pad}
TRAIN_FLAGS=${TRAIN_FLAGS:---schedule cosine --ema-decay 0.99 --epoch-shuffle --crop-scale 1.0}
EVAL_FLAGS=${EVAL_FLAGS:-}
bin=target/release
mkdir -p "$OUT"
. experiments/lib/stages.sh # (the script has cd-ed to the repository root)
# Pretraining set: a copy of round 2's clean set, then `collect` appends the extra episodes.
if [ ! -d "$PRE_DATA" ]; then
  [ -d runs/demos/pretrain_clean ] || { echo "run experiments/learned_dart.sh (clean) first"; exit 1; }
  rm -rf "$PRE_DATA.tmp"
  cp -a runs/demos/pretrain_clean "$PRE_DATA.tmp"
  [ "$EXTRA_PIPER" -gt 0 ] && timed collect_extra_piper $bin/collect --scene scenes/piper_red_cube.toml \
      --episodes "$EXTRA_PIPER" --seed 1040 --images --out "$PRE_DATA.tmp"
  [ "$EXTRA_SPATIAL" -gt 0 ] && timed collect_extra_spatial $bin/collect --scene scenes/libero_spatial_0.toml \
      --episodes "$EXTRA_SPATIAL" --seed 1040 --images --out "$PRE_DATA.tmp"
  mv "$PRE_DATA.tmp" "$PRE_DATA"
fi
stage pretrain pretrain --data "$PRE_DATA" --preset small $PRE_FLAGS --steps "$PRE_STEPS" --lr 5e-4 \
    --warmup 200 --checkpoint-every 250 --seed 0 $TRAIN_FLAGS
for task in $TASKS; do
  scene=$(scene_of "$task")
  stage "ft_lora_$task" finetune --data "runs/demos/${task}_clean" --base "$OUT/pretrain/checkpoint" \
      --adapter lora --steps "$FT_STEPS" --lr 5e-4 --warmup 100 --checkpoint-every 250 --seed 0 $TRAIN_FLAGS
  f=$OUT/eval_lora_$task.jsonl
  if [ ! -f "$f" ]; then
    timed "eval_lora_$task" $bin/rollout --scene "$scene" --episodes "$EVAL_EPISODES" --seed 100 \
        --policy "$OUT/ft_lora_$task/checkpoint" --json $EVAL_FLAGS > "$f.tmp"
    mv "$f.tmp" "$f"
  fi
  echo "$task: policy $(grep -c '"success":true' "$f")/$EVAL_EPISODES"
done
