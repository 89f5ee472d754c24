#!/usr/bin/env bash
# Issue 11, round 2 ablations on the pipelines of experiments/learned_dart.sh (run those first):
# temporal ensembling at evaluation (`rollout --temporal-ensemble 0.1`, off by default; the paper
# executes 5 of 10 actions per chunk) of the clean and DART fine-tunes, and 1500-step fine-tunes
# (Piper, then Spatial) of the clean base. Same held-out seeds (100-149); CPU / wall seconds and the load
# average go to <OUT>/cpu.tsv. Finished stages are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=target/release
M=${M:-0.1}
. experiments/lib/stages.sh # (the script has cd-ed to the repository root)
evaluate() { # out dir, task, run tag (e.g. _long), extra rollout flags, file name
  local out=$1 task=$2 tag=$3 flags=$4 name=$5
  [ -f "$out/$name.jsonl" ] && return
  timed_in "$out" "$name" $bin/rollout --scene "$(scene_of "$task")" --episodes 50 --seed 100 \
      --policy "$out/ft_lora_$task$tag/checkpoint" --json $flags > "$out/$name.jsonl.tmp"
  mv "$out/$name.jsonl.tmp" "$out/$name.jsonl"
  echo "$out $name: $(grep -c '"success":true' "$out/$name.jsonl")/50"
}
for out in runs/learned/clean runs/learned/dart; do
  for task in spatial piper; do
    evaluate $out $task "" "--temporal-ensemble $M" "eval_te${M}_lora_$task"
  done
done
out=runs/learned/clean
for task in ${LONG_TASKS:-piper spatial}; do
  run=$out/ft_lora_${task}_long
  if [ ! -f "$run/DONE" ]; then
    resume=""; [ -d "$run/checkpoint" ] && resume="--resume"
    timed_in $out ft_lora_${task}_long $bin/train finetune --data runs/demos/${task}_clean --base $out/pretrain/checkpoint \
        --adapter lora --steps 1500 --lr 5e-4 --warmup 100 --checkpoint-every 250 --seed 0 --schedule cosine \
        --ema-decay 0.99 --epoch-shuffle --crop-scale 1.0 --out "$run" $resume
    touch "$run/DONE"
  fi
  evaluate $out $task _long "" eval_lora_${task}_long
  evaluate $out $task _long "--temporal-ensemble $M" "eval_te${M}_lora_${task}_long"
done
