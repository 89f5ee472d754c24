#!/usr/bin/env bash
# Update-direction analysis (paper Sec. 5, Table 4, Fig. 3) of a PhaseLoRA and a scalar-gated
# LoRA policy, both fine-tuned from the same frozen base on the same demonstrations with the
# fine-tuning recipe of experiments/learned_policies.sh (600 steps). Closed-loop rollouts on
# held-out seeds write per-step records; `analyze` computes the statistics and the figures; one
# PhaseLoRA episode is also recorded for the Rerun viewer and read back (`rrd_info`).
#
# Base: the frozen base weights inside runs/learned/ft_lora_spatial/checkpoint (issue 11's
# pretrained base; the pretraining run itself is not committed). Needs a Vulkan driver for the
# policies' cameras (Mesa lavapipe on a CPU machine). Re-running skips finished stages and
# resumes an interrupted fine-tune.
set -euo pipefail
cd "$(dirname "$0")/.."
EPISODES=${EPISODES:-20}
SEED=${SEED:-100}
FT_STEPS=${FT_STEPS:-600}
OUT=${OUT:-runs/update_direction}
BASE=${BASE:-runs/learned/ft_lora_spatial/checkpoint}
TRAIN_FLAGS=${TRAIN_FLAGS:---schedule cosine --ema-decay 0.99 --epoch-shuffle --crop-scale 1.0}
mkdir -p "$OUT"
bin=target/release
cargo build --release --workspace --bins

# The fine-tuning set of issue 11 (re-created deterministically; 1 GB of images, not committed).
d=runs/demos/spatial
[ -d "$d" ] || { $bin/collect --scene scenes/libero_spatial_0.toml --episodes 50 --seed 5000 --images --out "$d.tmp" \
    && mv "$d.tmp" "$d"; }

finetune() { # label, adapter
  local dir="$OUT/ft_$1"
  if [ -f "$dir/DONE" ]; then echo "[$1] done"; return; fi
  local resume=""
  [ -f "$dir/checkpoint/checkpoint.json" ] && resume="--resume"
  /usr/bin/time -f "%U %S %e" -o "$OUT/.time_ft_$1" $bin/train finetune --data "$d" --base "$BASE" --adapter "$2" \
      --steps "$FT_STEPS" --lr 5e-4 --warmup 100 --checkpoint-every 100 --seed 0 $TRAIN_FLAGS --out "$dir" $resume
  read -r u s e < "$OUT/.time_ft_$1"
  printf 'ft_%s\t%s\t%s\n' "$1" "$(echo "$u + $s" | bc)" "$e" >> "$OUT/cpu.tsv"
  # The frozen base is bit-identical to the one it came from: commit a link, not a 4.5 MB copy.
  if cmp -s "$dir/checkpoint/base.safetensors" "$BASE/base.safetensors"; then
    ln -sfr "$BASE/base.safetensors" "$dir/checkpoint/base.safetensors"
  fi
  touch "$dir/DONE"
}
finetune PhaseLoRA phaselora
finetune ScalarGate scalar_gate

for label in PhaseLoRA ScalarGate; do
  [ -f "$OUT/$label.jsonl" ] || $bin/rollout --scene scenes/libero_spatial_0.toml --episodes "$EPISODES" --seed "$SEED" \
      --policy "$OUT/ft_$label/checkpoint" --label "$label" --records-suite spatial --records "$OUT/$label.jsonl" \
      --json > "$OUT/eval_$label.jsonl"
done
$bin/analyze "$OUT/PhaseLoRA.jsonl" "$OUT/ScalarGate.jsonl" --out "$OUT"
$bin/analyze "$OUT/PhaseLoRA.jsonl" "$OUT/ScalarGate.jsonl" --axis steps --out "$OUT/steps_axis"
# Sensitivity to the neighbourhood on the query axis (±1 query = ±5 control steps).
for w in 1 2; do
  $bin/analyze "$OUT/PhaseLoRA.jsonl" "$OUT/ScalarGate.jsonl" --window $w --out "$OUT/window_$w"
done

# One PhaseLoRA episode for the viewer (first held-out seed), read back.
rrd=${RRD:-/tmp/phaselora_spatial_seed$SEED.rrd}
$bin/rollout --scene scenes/libero_spatial_0.toml --episodes 1 --seed "$SEED" --policy "$OUT/ft_PhaseLoRA/checkpoint" \
    --rerun "$rrd" > "$OUT/rrd_rollout.txt"
$bin/rrd_info "$rrd" | tee "$OUT/rrd_info.txt"
