#!/usr/bin/env bash
# Issue 11 benchmark: Markovian-expert demos -> pretrain (2 tasks) -> LoRA fine-tune per task
# (50 demos) -> 50 held-out closed-loop episodes per task, with the expert and the open-loop
# replay rates measured on the same seeds. CPU seconds (user + sys) of every stage go to
# $OUT/cpu.tsv. Re-running resumes: finished stages are skipped, interrupted ones continue.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-runs/learned}
PRE_STEPS=${PRE_STEPS:-3000}
FT_STEPS=${FT_STEPS:-1500}
EVAL_EPISODES=${EVAL_EPISODES:-50}
EVAL_SEED=${EVAL_SEED:-100}
ADAPTER=${ADAPTER:-lora}
# The image path and training switches of this preset (see crates/policy/README.md).
PRE_FLAGS=${PRE_FLAGS:---image-size 64 --patch-size 16 --resize-with-pad}
TRAIN_FLAGS=${TRAIN_FLAGS:---schedule cosine --ema-decay 0.99 --epoch-shuffle --crop-scale 1.0}
mkdir -p "$OUT"
bin=target/release
cargo build --release --workspace --bins
collect() { # name, then collect args
  local d=runs/demos/$1; shift
  [ -d "$d" ] || { $bin/collect "$@" --images --out "$d.tmp" && mv "$d.tmp" "$d"; }
}
collect pretrain --scene scenes/libero_spatial_0.toml --scene scenes/piper_red_cube.toml --episodes 40 --seed 1000
collect spatial --scene scenes/libero_spatial_0.toml --episodes 50 --seed 5000
collect piper --scene scenes/piper_red_cube.toml --episodes 50 --seed 5000
# The shared helpers (stage, scene_of); this script keeps its own `timed` (defined after them).
. experiments/lib/stages.sh # (the script has cd-ed to the repository root)
timed() { # stage name, then the command
  local name=$1; shift
  local start; start=$(date +%s)
  /usr/bin/time -f "%U %S" -o "$OUT/.time_$name" "$@"
  read -r u s < "$OUT/.time_$name"
  printf '%s\t%s\t%s\n' "$name" "$(echo "$u + $s" | bc)" "$(( $(date +%s) - start ))" >> "$OUT/cpu.tsv"
}
stage pretrain pretrain --data runs/demos/pretrain --preset small $PRE_FLAGS --steps "$PRE_STEPS" --lr 5e-4 \
    --warmup 200 --checkpoint-every 250 --seed 0 $TRAIN_FLAGS
for task in spatial piper; do
  stage "ft_${ADAPTER}_$task" finetune --data "runs/demos/$task" --base "$OUT/pretrain/checkpoint" --adapter "$ADAPTER" \
      --steps "$FT_STEPS" --lr 5e-4 --warmup 100 --checkpoint-every 250 --seed 0 $TRAIN_FLAGS
done
for task in spatial piper; do
  scene=$(scene_of $task)
  f="$OUT/eval_${ADAPTER}_$task.jsonl"
  if [ ! -f "$f" ]; then
    timed "eval_${ADAPTER}_$task" $bin/rollout --scene "$scene" --episodes "$EVAL_EPISODES" --seed "$EVAL_SEED" \
        --policy "$OUT/ft_${ADAPTER}_$task/checkpoint" --json > "$f.tmp" && mv "$f.tmp" "$f"
  fi
  [ -f "$OUT/expert_$task.jsonl" ] || $bin/rollout --scene "$scene" --episodes "$EVAL_EPISODES" --seed "$EVAL_SEED" --json > "$OUT/expert_$task.jsonl"
  for src in 5000 5001 5002; do
    g="$OUT/replay_${task}_$src.jsonl"
    [ -f "$g" ] || $bin/rollout --scene "$scene" --episodes "$EVAL_EPISODES" --seed "$EVAL_SEED" --replay-demo $src --json > "$g"
  done
  echo "$task: policy $(grep -c '"success":true' "$f")/$EVAL_EPISODES, expert $(grep -c '"success":true' "$OUT/expert_$task.jsonl")/$EVAL_EPISODES, replay $(for s in 5000 5001 5002; do grep -c '"success":true' "$OUT/replay_${task}_$s.jsonl"; done | tr '\n' ' ')"
done
