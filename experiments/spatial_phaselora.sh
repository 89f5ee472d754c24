#!/usr/bin/env bash
# End-to-end experiment on this 2-core CPU machine: scripted demos with both cameras ->
# pretrain the `small` policy on two tasks -> fine-tune LoRA and PhaseLoRA on the
# LIBERO-Spatial-style task -> closed-loop evaluation in the simulator.
# Re-running resumes: finished stages are skipped, interrupted ones continue with --resume.
set -euo pipefail
cd "$(dirname "$0")/.."
PRE_STEPS=${PRE_STEPS:-1500}
FT_STEPS=${FT_STEPS:-600}
EVAL_EPISODES=${EVAL_EPISODES:-20}
OUT=${OUT:-runs/spatial_phaselora}
# Extra pretraining flags, e.g. PRETRAIN_FLAGS=--state-in-prefix.
mkdir -p "$OUT"
bin=target/release
cargo build --release --workspace --bins

[ -d runs/demos/pretrain ] || $bin/collect --scene scenes/libero_spatial_0.toml --scene scenes/piper_red_cube.toml \
    --episodes 40 --seed 1000 --images --out runs/demos/pretrain
[ -d runs/demos/spatial ] || $bin/collect --scene scenes/libero_spatial_0.toml --episodes 30 --seed 5000 --images \
    --out runs/demos/spatial

stage() { # name, then the train arguments
  local name=$1; shift
  local dir="$OUT/$name"
  if [ -f "$dir/DONE" ]; then echo "[$name] done"; return; fi
  local resume=""
  [ -d "$dir/checkpoint" ] && resume="--resume"
  "$bin/train" "$@" --out "$dir" $resume
  touch "$dir/DONE"
}
stage pretrain pretrain --data runs/demos/pretrain --preset small --steps "$PRE_STEPS" --lr 5e-4 --warmup 100 --checkpoint-every 250 --seed 0 ${PRETRAIN_FLAGS:-}
for adapter in lora phaselora; do
  stage "ft_$adapter" finetune --data runs/demos/spatial --base "$OUT/pretrain/checkpoint" --adapter "$adapter" \
      --steps "$FT_STEPS" --lr 5e-4 --warmup 50 --checkpoint-every 200 --seed 0
done
for model in pretrain ft_lora ft_phaselora; do
  if [ ! -f "$OUT/eval_$model.jsonl" ]; then
    $bin/rollout --scene scenes/libero_spatial_0.toml --episodes "$EVAL_EPISODES" --seed 100 \
        --policy "$OUT/$model/checkpoint" --json > "$OUT/eval_$model.tmp" && mv "$OUT/eval_$model.tmp" "$OUT/eval_$model.jsonl"
  fi
  echo "$model: $(grep -c '"success":true' "$OUT/eval_$model.jsonl")/$EVAL_EPISODES successes"
done
