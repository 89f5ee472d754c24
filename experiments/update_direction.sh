#!/usr/bin/env bash
# Update-direction analysis (paper Sec. 5, Table 4, Fig. 3) of the end-to-end experiment's
# PhaseLoRA policy and a scalar-gated LoRA policy fine-tuned on the same data from the same
# frozen base. Closed-loop rollouts write per-step records; `analyze` computes the statistics.
# Needs a Vulkan driver for the policies' cameras (Mesa lavapipe on a CPU machine).
set -euo pipefail
cd "$(dirname "$0")/.."
EPISODES=${EPISODES:-20}
OUT=${OUT:-runs/update_direction}
PHASE=${PHASE:-runs/spatial_phaselora/ft_phaselora/checkpoint}
GATE=${GATE:-runs/spatial_scalar_gate/ft_scalar_gate/checkpoint}
mkdir -p "$OUT"
bin=target/release
cargo build --release --bin rollout --bin analyze --bin collect --bin train

# The scalar-gate policy: same demonstrations (re-created deterministically), same frozen base
# (the base weights inside the PhaseLoRA checkpoint), same recipe as the PhaseLoRA fine-tune.
if [ ! -f "$GATE/checkpoint.json" ]; then
  [ -d runs/demos/spatial ] || $bin/collect --scene scenes/libero_spatial_0.toml --episodes 30 --seed 5000 \
      --images --out runs/demos/spatial
  $bin/train finetune --data runs/demos/spatial --base "$PHASE" --adapter scalar_gate --steps 600 --lr 5e-4 \
      --warmup 50 --checkpoint-every 200 --seed 0 --out "$(dirname "$GATE")"
fi
for pair in "PhaseLoRA:$PHASE" "ScalarGate:$GATE"; do
  label=${pair%%:*}; ckpt=${pair#*:}
  [ -f "$OUT/$label.jsonl" ] || $bin/rollout --scene scenes/libero_spatial_0.toml --episodes "$EPISODES" --seed 100 \
      --policy "$ckpt" --label "$label" --records-suite spatial --records "$OUT/$label.jsonl" --json > "$OUT/eval_$label.jsonl"
done
$bin/analyze "$OUT/PhaseLoRA.jsonl" "$OUT/ScalarGate.jsonl" --out "$OUT"
$bin/analyze "$OUT/PhaseLoRA.jsonl" "$OUT/ScalarGate.jsonl" --axis steps --out "$OUT/steps_axis"
