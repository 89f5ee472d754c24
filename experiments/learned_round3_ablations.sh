#!/usr/bin/env bash
# Issue 11, round 3 ablations on the pipeline of experiments/learned_round3.sh (run it first):
# the expert and the open-loop replay re-measured with this code; temporal ensembling at
# evaluation (`--temporal-ensemble 0.1`, off by default); the pretrained base without fine-tuning
# (fine-tune step 0); a 600-step Piper fine-tune (learning curve, success per CPU-minute); and the
# attribution run: 4000 pretraining steps on round 2's smaller pretraining set (no extra demos),
# so that "more steps" and "more demonstrations" are told apart. Same held-out seeds (100-149);
# CPU / wall seconds go to <OUT>/cpu.tsv. Finished stages are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=target/release
OUT=${OUT:-runs/learned/r3}
M=${M:-0.1}
. experiments/lib/stages.sh # (the script has cd-ed to the repository root)
evaluate() { # out dir, task, checkpoint, extra rollout flags, file name
  local out=$1 task=$2 ckpt=$3 flags=$4 name=$5
  [ -f "$out/$name.jsonl" ] && return
  timed_in "$out" "$name" $bin/rollout --scene "$(scene_of "$task")" --episodes 50 --seed 100 \
      --policy "$ckpt" --json $flags > "$out/$name.jsonl.tmp"
  mv "$out/$name.jsonl.tmp" "$out/$name.jsonl"
  echo "$out $name: $(grep -c '"success":true' "$out/$name.jsonl")/50"
}
# Expert and open-loop replay with this code (physics only, cheap).
for task in piper spatial; do
  scene=$(scene_of "$task")
  [ -f "$OUT/expert_$task.jsonl" ] || $bin/rollout --scene "$scene" --episodes 50 --seed 100 --json > "$OUT/expert_$task.jsonl"
  for src in 5000 5001 5002; do
    g="$OUT/replay_${task}_$src.jsonl"
    [ -f "$g" ] || $bin/rollout --scene "$scene" --episodes 50 --seed 100 --replay-demo $src --json > "$g"
  done
  echo "$task: expert $(grep -c '"success":true' "$OUT/expert_$task.jsonl")/50, replay $(for s in 5000 5001 5002; do grep -c '"success":true' "$OUT/replay_${task}_$s.jsonl"; done | tr '\n' ' ')"
done
for task in piper spatial; do
  evaluate "$OUT" $task "$OUT/ft_lora_$task/checkpoint" "--temporal-ensemble $M" "eval_te${M}_lora_$task"
done
# Fine-tune step 0: the pretrained base itself.
evaluate "$OUT" piper "$OUT/pretrain/checkpoint" "" eval_lora_piper_s0
# 600-step Piper fine-tune of the same base (its own cosine horizon).
run=$OUT/ft_lora_piper_600
if [ ! -f "$run/DONE" ]; then
  resume=""; [ -d "$run/checkpoint" ] && resume="--resume"
  timed_in "$OUT" ft_lora_piper_600 $bin/train finetune --data runs/demos/piper_clean --base "$OUT/pretrain/checkpoint" \
      --adapter lora --steps 600 --lr 5e-4 --warmup 100 --checkpoint-every 200 --seed 0 --schedule cosine \
      --ema-decay 0.99 --epoch-shuffle --crop-scale 1.0 --out "$run" $resume
  touch "$run/DONE"
fi
evaluate "$OUT" piper "$run/checkpoint" "" eval_lora_piper_600
# Attribution: round 2's pretraining set (40 + 40 demos), 4000 steps, Piper only.
if [ "${ATTRIBUTION:-1}" = 1 ]; then
  OUT=${OUT}_olddata PRE_DATA=runs/demos/pretrain_clean EXTRA_PIPER=0 EXTRA_SPATIAL=0 PRE_STEPS=4000 \
      FT_STEPS=1500 TASKS=piper experiments/learned_round3.sh
fi
