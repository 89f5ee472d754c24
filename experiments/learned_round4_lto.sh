#!/usr/bin/env bash
# Issue 11, round 4: leave-target-out. Round 3's base was pretrained on 158 demonstrations of the
# target Piper task itself (base alone 82 %), so its 50-demonstration LoRA fine-tune said little
# about what an adapter learns. Here the pretraining set holds NO piper_red_cube demonstration
# (nor scenes/piper_real/00_red_cube.toml, the same task with fixed init states): the 80 Spatial
# demonstrations of round 3's set (seeds 1000-1039 + 1040-1079, hard-linked, not re-collected)
# plus goal-driven-expert demonstrations of the three other Piper tasks (tennis ball, cuboid,
# apple; seeds from $SEED0, disjoint from the fine-tuning seeds 5000-5049 and the held-out seeds 100-149).
# Their cameras and image settings are those of piper_red_cube.toml (same [[cameras]] blocks).
# Then, as round 3: LoRA on the same 50 red-cube demonstrations (runs/demos/piper_clean), and
# evaluation on held-out seeds 100-149 of the fine-tune and (BASE_EPISODES) of the base alone.
# CPU seconds (user + sys) of every stage go to $OUT/cpu.tsv. Resumable: finished stages are
# skipped; an interrupted training stage continues from its last checkpoint.
#
#   OUT=runs/learned/r4_lto PER_TASK=50 PRE_STEPS=4000 FT_STEPS=1500 experiments/learned_round4_lto.sh
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-runs/learned/r4_lto}
PER_TASK=${PER_TASK:-50}
SEED0=${SEED0:-2000}
PRE_DATA=${PRE_DATA:-runs/demos/pretrain_r4_lto_p${PER_TASK}}
SPATIAL_SRC=${SPATIAL_SRC:-runs/demos/pretrain_r3_p120_s40}
PRE_STEPS=${PRE_STEPS:-4000}
FT_STEPS=${FT_STEPS:-1500}
EVAL_EPISODES=${EVAL_EPISODES:-50}
BASE_EPISODES=${BASE_EPISODES:-20}
PRE_FLAGS=${PRE_FLAGS:---image-size 64 --patch-size 16 --resize-with-pad}
TRAIN_FLAGS=${TRAIN_FLAGS:---schedule cosine --ema-decay 0.99 --epoch-shuffle --crop-scale 1.0}
bin=target/release
target_scene=scenes/piper_red_cube.toml
mkdir -p "$OUT"
. experiments/lib/stages.sh # (the script has cd-ed to the repository root)
evaluate() { # name, policy, episodes, first seed (default: the held-out 100)
  local f=$OUT/$1.jsonl
  if [ ! -f "$f" ]; then
    timed "$1" $bin/rollout --scene "$target_scene" --episodes "$3" --seed "${4:-100}" --policy "$2" --json > "$f.tmp"
    mv "$f.tmp" "$f"
  fi
  echo "$1: $(grep -c '"success":true' "$f")/$3"
}
# Pretraining set: Spatial episodes of round 3's set (hard links), then the other Piper tasks.
if [ ! -d "$PRE_DATA" ]; then
  rm -rf "$PRE_DATA.tmp"; mkdir -p "$PRE_DATA.tmp"
  i=0
  for ep in "$SPATIAL_SRC"/ep_*; do
    grep -q '"task_id": "libero_spatial_0"' "$ep/episode.json" || continue
    cp -al "$ep" "$(printf '%s/ep_%06d' "$PRE_DATA.tmp" "$i")"; i=$((i + 1))
  done
  echo "spatial episodes: $i"
  # `collect --scene` runs the scripted pick-and-place expert, which fails on these layouts
  # (tennis ball 3/50, cuboid 0/30 on seeds 2000-); `collect --suite` runs the goal-driven expert
  # (runs/eval/expert_piper_real: 48 / 100 / 84 %) and keeps PER_TASK successes per task. Its
  # suite folder is scenes/piper_real without 00_red_cube (the target task), renumbered.
  sroot=runs/tmp/lto_scenes; rm -rf "$sroot"; mkdir -p "$sroot/piper_lto"
  k=0
  for t in 01_tennis_ball 02_cuboid 03_apple; do
    sed 's#"\.\./\.\./assets/#"../../../../assets/#' "scenes/piper_real/$t.toml" > "$sroot/piper_lto/0${k}_${t#0?_}.toml"
    cp "scenes/piper_real/$t.init.json" "$sroot/piper_lto/"
    k=$((k + 1))
  done
  timed collect_other_piper $bin/collect --suite piper_lto --scenes-root "$sroot" --per-task "$PER_TASK" \
      --max-attempts 200 --seed "$SEED0" --images --out "$PRE_DATA.tmp"
  mv "$PRE_DATA.tmp" "$PRE_DATA"
fi
# The point of the round: no target-task demonstration in pretraining.
if grep -l '"task_id": "piper_red_cube"' "$PRE_DATA"/ep_*/episode.json | grep -q .; then
  echo "pretraining set $PRE_DATA holds piper_red_cube episodes"; exit 1
fi
grep -h '"task_id"' "$PRE_DATA"/ep_*/episode.json | sort | uniq -c | tee "$OUT/pretrain_set.txt"
stage pretrain pretrain --data "$PRE_DATA" --preset small $PRE_FLAGS --steps "$PRE_STEPS" --lr 5e-4 \
    --warmup 200 --checkpoint-every 250 --seed 0 $TRAIN_FLAGS
evaluate eval_base_piper "$OUT/pretrain/checkpoint" "$BASE_EPISODES"
stage ft_lora_piper finetune --data runs/demos/piper_clean --base "$OUT/pretrain/checkpoint" \
    --adapter lora --steps "$FT_STEPS" --lr 5e-4 --warmup 100 --checkpoint-every 250 --seed 0 $TRAIN_FLAGS
evaluate eval_lora_piper "$OUT/ft_lora_piper/checkpoint" "$EVAL_EPISODES"
# Diagnostics: the fine-tune on 20 of its own fine-tuning layouts (fit, not generalisation),
# and a longer LoRA fine-tune (LONG_STEPS, its own cosine horizon; 0 skips it).
LONG_STEPS=${LONG_STEPS:-3000}
evaluate eval_lora_piper_seeds5000-5019 "$OUT/ft_lora_piper/checkpoint" 20 5000
if [ "$LONG_STEPS" -gt 0 ]; then
  stage "ft_lora_piper_$LONG_STEPS" finetune --data runs/demos/piper_clean --base "$OUT/pretrain/checkpoint" \
      --adapter lora --steps "$LONG_STEPS" --lr 5e-4 --warmup 100 --checkpoint-every 250 --seed 0 $TRAIN_FLAGS
  evaluate "eval_lora_piper_$LONG_STEPS" "$OUT/ft_lora_piper_$LONG_STEPS/checkpoint" "$EVAL_EPISODES"
  evaluate "eval_lora_piper_${LONG_STEPS}_seeds5000-5019" "$OUT/ft_lora_piper_$LONG_STEPS/checkpoint" 20 5000
fi
