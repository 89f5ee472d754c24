#!/usr/bin/env bash
# Issue 11, round 5: why round 4's LoRA fine-tune cannot fit 50 red-cube demonstrations, and the
# fix. Every variant fine-tunes round 4's leave-target-out base (runs/learned/r4_lto/pretrain: no
# piper_red_cube demonstration in pretraining; base alone 0/20) on the same 50 demonstrations
# (runs/demos/piper_clean, seeds 5000-5049) and is screened on 20 of its own fine-tuning layouts
# (seeds 5000-5019: does it fit?) and 20 held-out layouts (seeds 100-119). FULL variants get the
# other 30 held-out layouts (seeds 120-149), so that they have the 50 held-out episodes 100-149
# (`<name>_held50.jsonl` = 100-119 + 120-149).
#
# Finding (see runs/learned/RESULTS.md, round 5): the base's normalisation statistics have the yaw
# action (drz, dim 5) constant (q01 = q99 = 0: no pretraining demonstration yaws), and with
# `--norm-stats base` (round 4) a constant dimension un-normalises to exactly its constant, so the
# fine-tuned policy can never yaw (its rollouts' mean |drz| is 0.0), while 37 % of the red-cube
# demonstrations' steps yaw the gripper onto the cube's faces. `--norm-stats merge` keeps the base's
# scales and frees the dimensions the base had constant.
#
# Resumable: finished stages are skipped, an interrupted fine-tune continues from its checkpoint.
# CPU seconds (user + sys) of every stage go to $OUT/cpu.tsv.
#
#   OUT=runs/learned/r5 ONLY="merge data" FULL="merge" experiments/learned_round5.sh
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-runs/learned/r5}
BASE=${BASE:-runs/learned/r4_lto/pretrain/checkpoint}
FT_DATA=${FT_DATA:-runs/demos/piper_clean}
ONLY=${ONLY:-}   # space-separated variant names to run (empty: all)
FULL=${FULL:-}   # variants that also get held-out seeds 120-149
TRAIN_FLAGS=${TRAIN_FLAGS:---schedule cosine --ema-decay 0.99 --epoch-shuffle --crop-scale 1.0}
bin=target/release
target_scene=scenes/piper_red_cube.toml
mkdir -p "$OUT"
. experiments/lib/stages.sh # (the script has cd-ed to the repository root)
evaluate() { # name, policy, episodes, first seed
  local f=$OUT/$1.jsonl
  if [ ! -f "$f" ]; then
    timed "$1" $bin/rollout --scene "$target_scene" --episodes "$3" --seed "$4" --policy "$2" --json > "$f.tmp"
    grep '^{' "$f.tmp" > "$f"; rm "$f.tmp"
  fi
  echo "$1: $(grep -c '"success":true' "$f")/$3"
}
# variant NAME LR STEPS EXTRA-FINETUNE-FLAGS...: LoRA (ranks 8 / 16 unless EXTRA says otherwise)
# from $BASE, warmup 100, seed 0, round 4's training switches; then the screens.
variant() {
  local name=$1 lr=$2 steps=$3; shift 3
  if [ -n "$ONLY" ] && [[ " $ONLY " != *" $name "* ]]; then return; fi
  stage "ft_$name" finetune --data "$FT_DATA" --base "$BASE" --adapter lora --steps "$steps" \
      --lr "$lr" --warmup 100 --checkpoint-every 250 --seed 0 $TRAIN_FLAGS "$@"
  local ck=$OUT/ft_$name/checkpoint
  evaluate "${name}_own" "$ck" 20 5000
  evaluate "${name}_held" "$ck" 20 100
  if [[ " $FULL " == *" $name "* ]]; then
    evaluate "${name}_held120" "$ck" 30 120
    cat "$OUT/${name}_held.jsonl" "$OUT/${name}_held120.jsonl" > "$OUT/${name}_held50.jsonl"
    echo "${name}_held50: $(grep -c '"success":true' "$OUT/${name}_held50.jsonl")/50"
  fi
}
# The control is round 4's fine-tune (runs/learned/r4_lto/ft_lora_piper: these settings with
# `--norm-stats base`, yaw pinned at 0); `variant base_stats 5e-4 1500 --norm-stats base` re-runs it.
# Issue point 4: the base's scales, the data's for the dimensions the base had constant.
variant merge 5e-4 1500 --norm-stats merge
# openpi: statistics recomputed on the fine-tuning set (every dimension rescaled).
variant data 5e-4 1500 --norm-stats data
# LR: LoRA usually wants more than full training.
variant merge_lr2e-3 2e-3 1500 --norm-stats merge
# Placement: the frozen vision path never saw a red cube; train the patch embedding too
# (paper: backbone frozen; a documented switch).
variant merge_patch 5e-4 1500 --norm-stats merge --also-train patch_embed
# Capacity: ranks 4x.
variant merge_rank4x 5e-4 1500 --norm-stats merge --vlm-rank 32 --expert-rank 64
# Diagnostic upper bound, not a LoRA result: every base parameter trained as well (an empty
# prefix matches every path), i.e. full fine-tuning of the base on the 50 demonstrations.
variant merge_full 5e-4 1500 --norm-stats merge --also-train ""
# Diagnostic split of merge_full: the whole prefix (VLM) side trained (patch embedding, image /
# text positions and embeddings, every prefix layer), the action expert by LoRA only.
variant merge_prefix_full 5e-4 1500 --norm-stats merge --also-train patch_embed,image_pos,token_embed,text_pos,prefix_layers
