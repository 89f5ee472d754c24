#!/usr/bin/env bash
# Issue 11, round 2: the pipeline of experiments/learned_policies.sh (2-task pretraining -> LoRA
# fine-tune per task on 50 demos -> 50 held-out closed-loop episodes, seeds 100-149) with DART-style
# noise-injected demonstrations (`collect --action-noise`: seeded noise on the applied action, the
# expert's clean action as the label) for pretraining and fine-tuning. The expert and open-loop
# replay rates are re-measured on the same seeds with the same code. CPU seconds (user + sys) of
# every stage go to $OUT/cpu.tsv with wall seconds and the load average at the end; collection and
# evaluation are reported beside the 45 CPU-minute training budget, not in it. Resumable: finished
# stages are skipped; an interrupted training stage continues from its last checkpoint.
#
#   OUT=runs/learned/dart AN=0.15 RN=0.15 NC=0.8 PRE_STEPS=1500 FT_STEPS=600 experiments/learned_dart.sh
# AN=0 gives clean demonstrations (the paper's setting).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-runs/learned/dart}
TASKS=${TASKS:-spatial piper}
AN=${AN:-0.15}  # translation noise std (action units)
RN=${RN:-$AN}   # rotation noise std
NC=${NC:-0.8}   # step-to-step correlation
TAG=${TAG:-n${AN}_${RN}_c${NC}}
PRE_STEPS=${PRE_STEPS:-1500}
FT_STEPS=${FT_STEPS:-600}
EPISODES=${EPISODES:-50}
EVAL_EPISODES=${EVAL_EPISODES:-50}
EVAL_SEED=${EVAL_SEED:-100}
ADAPTER=${ADAPTER:-lora}
PRE_FLAGS=${PRE_FLAGS:---image-size 64 --patch-size 16 --resize-with-pad}
TRAIN_FLAGS=${TRAIN_FLAGS:---schedule cosine --ema-decay 0.99 --epoch-shuffle --crop-scale 1.0}
EVAL_FLAGS=${EVAL_FLAGS:-}
bin=target/release
mkdir -p "$OUT"
. experiments/lib/stages.sh # (the script has cd-ed to the repository root)
noise_args="--action-noise $AN --rotation-noise $RN --noise-corr $NC"
collect() { # name, then collect args
  local d=runs/demos/$1; shift
  if [ ! -d "$d" ]; then
    rm -rf "$d.tmp"
    timed "collect_$(basename "$d")" $bin/collect "$@" $noise_args --images --out "$d.tmp"
    mv "$d.tmp" "$d"
  fi
}
collect "pretrain_$TAG" --scene scenes/libero_spatial_0.toml --scene scenes/piper_red_cube.toml --episodes 40 --seed 1000
stage pretrain pretrain --data "runs/demos/pretrain_$TAG" --preset small $PRE_FLAGS --steps "$PRE_STEPS" --lr 5e-4 \
    --warmup 200 --checkpoint-every 250 --seed 0 $TRAIN_FLAGS
for task in $TASKS; do
  scene=$(scene_of "$task")
  collect "${task}_$TAG" --scene "$scene" --episodes "$EPISODES" --seed 5000
  stage "ft_${ADAPTER}_$task" finetune --data "runs/demos/${task}_$TAG" --base "$OUT/pretrain/checkpoint" \
      --adapter "$ADAPTER" --steps "$FT_STEPS" --lr 5e-4 --warmup 100 --checkpoint-every 200 --seed 0 $TRAIN_FLAGS
  f=$OUT/eval_${ADAPTER}_$task.jsonl
  if [ ! -f "$f" ]; then
    timed "eval_${ADAPTER}_$task" $bin/rollout --scene "$scene" --episodes "$EVAL_EPISODES" --seed "$EVAL_SEED" \
        --policy "$OUT/ft_${ADAPTER}_$task/checkpoint" --json $EVAL_FLAGS > "$f.tmp"
    mv "$f.tmp" "$f"
  fi
  echo "$task: policy $(grep -c '"success":true' "$f")/$EVAL_EPISODES"
done
# Expert and open-loop replay on the same seeds (physics only, cheap).
for task in $TASKS; do
  scene=$(scene_of "$task")
  [ -f "$OUT/expert_$task.jsonl" ] || $bin/rollout --scene "$scene" --episodes "$EVAL_EPISODES" --seed "$EVAL_SEED" --json > "$OUT/expert_$task.jsonl"
  for src in 5000 5001 5002; do
    g="$OUT/replay_${task}_$src.jsonl"
    [ -f "$g" ] || $bin/rollout --scene "$scene" --episodes "$EVAL_EPISODES" --seed "$EVAL_SEED" --replay-demo $src --json > "$g"
  done
  echo "$task: expert $(grep -c '"success":true' "$OUT/expert_$task.jsonl")/$EVAL_EPISODES, replay $(for s in 5000 5001 5002; do grep -c '"success":true' "$OUT/replay_${task}_$s.jsonl"; done | tr '\n' ' ')"
done
