#!/usr/bin/env bash
# Issue 11, round 3: further training seeds (SEED=1, 2, ...) of the 1500-step Piper LoRA fine-tune on
# the round-3 base (run after experiments/learned_round3.sh), evaluated on the same 50 held-out seeds.
#   SEED=1 experiments/learned_round3_seeds.sh
set -euo pipefail
cd "$(dirname "$0")/.."
SEED=${SEED:-1}
out=runs/learned/r3; run=$out/ft_lora_piper_seed$SEED; s=$(date +%s)
resume=""; [ -d "$run/checkpoint" ] && resume="--resume"
/usr/bin/time -f "%U %S" -o $out/.time_ft_lora_piper_seed$SEED target/release/train finetune --data runs/demos/piper_clean --base $out/pretrain/checkpoint \
  --adapter lora --steps 1500 --lr 5e-4 --warmup 100 --checkpoint-every 250 --seed $SEED --schedule cosine \
  --ema-decay 0.99 --epoch-shuffle --crop-scale 1.0 --out $run $resume
read -r u v < $out/.time_ft_lora_piper_seed$SEED
printf '%s\t%s\t%s\t%s\n' ft_lora_piper_seed$SEED "$(echo "$u + $v" | bc)" "$(( $(date +%s) - s ))" "$(cut -d' ' -f1-3 /proc/loadavg)" >> $out/cpu.tsv
touch $run/DONE; s=$(date +%s)
/usr/bin/time -f "%U %S" -o $out/.time_eval_lora_piper_seed$SEED target/release/rollout --scene scenes/piper_red_cube.toml --episodes 50 --seed 100 --policy $run/checkpoint --json > $out/eval_lora_piper_seed$SEED.jsonl
read -r u v < $out/.time_eval_lora_piper_seed$SEED
printf '%s\t%s\t%s\t%s\n' eval_lora_piper_seed$SEED "$(echo "$u + $v" | bc)" "$(( $(date +%s) - s ))" "$(cut -d' ' -f1-3 /proc/loadavg)" >> $out/cpu.tsv
echo "seed $SEED: $(grep -c '"success":true' $out/eval_lora_piper_seed$SEED.jsonl)/50"
