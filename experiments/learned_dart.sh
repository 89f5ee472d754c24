#!/usr/bin/env bash
# Issue 11, second round: LoRA fine-tunes on DART-style noise-injected demonstrations
# (`collect --action-noise`: seeded noise on the applied action, the expert's clean action as the
# label), from the pretrained base of experiments/learned_policies.sh, evaluated on the same 50
# held-out seeds (100-149). CPU seconds (user + sys) of every stage go to $OUT/cpu.tsv, collection
# included (not part of the 45 CPU-minute training budget, reported beside it). Resumable: finished
# stages are skipped; an interrupted fine-tune continues from its last checkpoint.
#
#   TASKS="spatial piper" TAG=dart AN=0.2 RN=0.2 NC=0.8 FT_STEPS=600 experiments/learned_dart.sh
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-runs/learned}
TASKS=${TASKS:-spatial piper}
TAG=${TAG:-dart}
AN=${AN:-0.2}   # translation noise std (action units)
RN=${RN:-$AN}   # rotation noise std
NC=${NC:-0.8}   # step-to-step correlation
FT_STEPS=${FT_STEPS:-600}
FT_LR=${FT_LR:-5e-4}
EPISODES=${EPISODES:-50}
EVAL_EPISODES=${EVAL_EPISODES:-50}
EVAL_SEED=${EVAL_SEED:-100}
ADAPTER=${ADAPTER:-lora}
TRAIN_FLAGS=${TRAIN_FLAGS:---schedule cosine --ema-decay 0.99 --epoch-shuffle --crop-scale 1.0}
bin=target/release
BASE=$OUT/pretrain/checkpoint
# The committed fine-tunes carry the frozen pretrained base; re-create the folder from one.
[ -f "$BASE/checkpoint.json" ] || python3 experiments/base_from_finetune.py "$OUT/ft_lora_spatial/checkpoint" "$BASE"
timed() { # stage name, then the command
  local name=$1; shift
  local start; start=$(date +%s)
  /usr/bin/time -f "%U %S" -o "$OUT/.time_$name" "$@"
  read -r u s < "$OUT/.time_$name"
  printf '%s\t%s\t%s\t%s\n' "$name" "$(echo "$u + $s" | bc)" "$(( $(date +%s) - start ))" "$(cut -d' ' -f1-3 /proc/loadavg)" >> "$OUT/cpu.tsv"
}
scene_of() { case $1 in spatial) echo scenes/libero_spatial_0.toml;; piper) echo scenes/piper_red_cube.toml;; esac; }
for task in $TASKS; do
  scene=$(scene_of "$task")
  demos=runs/demos/${task}_$TAG
  if [ ! -d "$demos" ]; then
    rm -rf "$demos.tmp"
    timed "collect_${task}_$TAG" $bin/collect --scene "$scene" --episodes "$EPISODES" --seed 5000 --images \
        --action-noise "$AN" --rotation-noise "$RN" --noise-corr "$NC" --out "$demos.tmp"
    mv "$demos.tmp" "$demos"
  fi
  run=$OUT/ft_${ADAPTER}_${task}_$TAG
  if [ ! -f "$run/DONE" ]; then
    resume=""
    [ -d "$run/checkpoint" ] && resume="--resume"
    timed "ft_${ADAPTER}_${task}_$TAG" $bin/train finetune --data "$demos" --base "$BASE" --adapter "$ADAPTER" \
        --steps "$FT_STEPS" --lr "$FT_LR" --warmup 100 --checkpoint-every 200 --seed 0 $TRAIN_FLAGS --out "$run" $resume
    touch "$run/DONE"
  fi
  f=$OUT/eval_${ADAPTER}_${task}_$TAG.jsonl
  if [ ! -f "$f" ]; then
    timed "eval_${ADAPTER}_${task}_$TAG" $bin/rollout --scene "$scene" --episodes "$EVAL_EPISODES" --seed "$EVAL_SEED" \
        --policy "$run/checkpoint" --json > "$f.tmp"
    mv "$f.tmp" "$f"
  fi
  echo "$task $TAG: policy $(grep -c '"success":true' "$f")/$EVAL_EPISODES"
done
