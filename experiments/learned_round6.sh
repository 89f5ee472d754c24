#!/usr/bin/env bash
# Issue 11, round 6: a leave-target-out base whose pretraining holds the target task's objects in
# other compositions. Round 5 found that the frozen round-4 base's grasp localisation of the red
# cube limits LoRA (LoRA 20/50, full fine-tuning 37/50); round 4's base had never seen a box
# grasped with the fingers turned onto its faces (its other Piper tasks come from the
# goal-driven expert; none yaws). Here the pretraining set is round 4's composition
# (Spatial-style + the three other Piper tasks via `collect --suite`), re-collected, plus
# scripted-expert demonstrations of eight new Piper scenes (scenes/piper_pretrain/: cubes and a
# block of other colours and sizes into plates of other colours, the red cube into a blue, green
# or white plate, other cubes into the yellow plate, two mirrored layouts, yaws up to +-0.8 /
# +-1.2 rad), as LIBERO-90 relates to its evaluation suites: the same objects, other
# compositions. No `piper_red_cube` episode (the target task: red cube into the yellow plate)
# is in pretraining; the script refuses to pretrain otherwise. Every new scene is checked
# first: the scripted expert must solve >= EXPERT_MIN of EXPERT_EPISODES episodes on seeds
# 3500- (disjoint from the collection seeds 3000-); a scene below that is left out.
#
# Then: the base alone (BASE_EPISODES held-out episodes), LoRA with `--norm-stats merge` (round
# 5's fix), and the `--also-train patch_embed` variant, each evaluated on the 50 held-out seeds
# 100-149 and on 20 of its own fine-tuning layouts (5000-5019); the expert and the open-loop
# replays of demos 5000-5002 on 100-149, re-measured with this code.
#
# Everything is (re)collected deterministically (runs/demos is not in the repository): the
# Spatial-style demos (seeds 1000-1079, as round 4's), the other Piper tasks (seeds from 2000,
# as round 4's), the new scenes (seeds 3000-), the 50 red-cube fine-tuning demos (seeds
# 5000-5049, as runs/demos/piper_clean of experiments/learned_dart.sh with AN=0). CPU seconds
# (user + sys) of every stage go to $OUT/cpu.tsv; the training rows are the 45 CPU-minute
# budget. Resumable: finished stages are skipped, an interrupted training continues from its
# last checkpoint.
#
#   OUT=runs/learned/r6 NEW_PER_SCENE=40 PRE_STEPS=4000 FT_STEPS=1500 experiments/learned_round6.sh
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-runs/learned/r6}
NEW_SCENES=${NEW_SCENES:-scenes/piper_pretrain}
NEW_PER_SCENE=${NEW_PER_SCENE:-40}
NEW_SEED=${NEW_SEED:-3000}
EXPERT_EPISODES=${EXPERT_EPISODES:-20}
EXPERT_MIN=${EXPERT_MIN:-18}
SPATIAL_EPISODES=${SPATIAL_EPISODES:-80}
PER_TASK=${PER_TASK:-50}
DEMOS=${DEMOS:-runs/demos/r6}
FT_DATA=${FT_DATA:-runs/demos/piper_clean}
PRE_DATA=${PRE_DATA:-$DEMOS/pretrain}
PRE_STEPS=${PRE_STEPS:-4000}
FT_STEPS=${FT_STEPS:-1500}
FT_LR=${FT_LR:-5e-4}               # the fine-tune's peak learning rate
FT_SEED=${FT_SEED:-0}              # the fine-tune's training seed
EVAL_EPISODES=${EVAL_EPISODES:-50}
BASE_EPISODES=${BASE_EPISODES:-20}
VARIANTS=${VARIANTS:-lora patch}   # lora: LoRA only; patch: + --also-train patch_embed
PRE_FLAGS=${PRE_FLAGS:---image-size 64 --patch-size 16 --resize-with-pad}
TRAIN_FLAGS=${TRAIN_FLAGS:---schedule cosine --ema-decay 0.99 --epoch-shuffle --crop-scale 1.0}
STOP_AFTER=${STOP_AFTER:-}         # "collect" or "pretrain": stop after that part
FLOOR=${FLOOR:-1}                  # 0: skip the expert / replay rows (a second instance)
BASE_EVAL=${BASE_EVAL:-1}          # 0: skip the base's evaluation (a second instance)
# Collect only these parts and stop (any of check spatial new ft other; for a second instance
# beside a running one, to use the wall clock; the parts are separate folders):
COLLECT_ONLY=${COLLECT_ONLY:-}
bin=target/release
target_scene=scenes/piper_red_cube.toml
mkdir -p "$OUT" "$DEMOS"
. experiments/lib/stages.sh # (the script has cd-ed to the repository root)
evaluate() { evaluate_target "$@"; } # (experiments/lib/stages.sh)
wanted() { [ -z "$COLLECT_ONLY" ] || [[ " $COLLECT_ONLY " == *" $1 "* ]]; }
collect_scene() { # part, dataset folder, then collect args (skipped once the folder exists)
  wanted "$1" || return 0
  local d=$2; shift 2
  if [ ! -d "$d" ]; then
    rm -rf "$d.tmp"
    timed "collect_$(basename "$d")" $bin/collect "$@" --images --out "$d.tmp"
    mv "$d.tmp" "$d"
  fi
}

# 1. The expert check of every new scene (no images; seeds disjoint from the collection's).
check=$OUT/expert_check.tsv
scene_args=()
if [ ! -f "$check" ] && { wanted check || wanted new; }; then
  rm -f "$check.tmp"
  for s in "$NEW_SCENES"/*.toml; do
    ok=$($bin/rollout --scene "$s" --episodes "$EXPERT_EPISODES" --seed $((NEW_SEED + 500)) --json | grep -c '"success":true' || true)
    printf '%s\t%s\t%s\n' "$s" "$ok" "$EXPERT_EPISODES" >> "$check.tmp"
  done
  mv "$check.tmp" "$check"
fi
if [ -f "$check" ]; then
cat "$check"
mapfile -t kept < <(awk -F'\t' -v m="$EXPERT_MIN" '$2 >= m { print $1 }' "$check")
[ "${#kept[@]}" -gt 0 ] || { echo "no new scene passes the expert check"; exit 1; }
for s in "${kept[@]}"; do scene_args+=(--scene "$s"); done
fi

# 2. Demonstrations.
collect_scene spatial "$DEMOS/spatial" --scene scenes/libero_spatial_0.toml --episodes "$SPATIAL_EPISODES" --seed 1000
collect_scene new "$DEMOS/new_piper" "${scene_args[@]}" --episodes "$NEW_PER_SCENE" --seed "$NEW_SEED"
collect_scene ft "$FT_DATA" --scene "$target_scene" --episodes 50 --seed 5000
if [ ! -d "$DEMOS/other_piper" ] && wanted other; then
  # Round 4's other Piper tasks: `collect --suite` (the goal-driven expert; the scripted one fails
  # on these layouts) on a copy of scenes/piper_real without 00_red_cube (the target task).
  sroot=runs/tmp/r6_lto_scenes; rm -rf "$sroot"; mkdir -p "$sroot/piper_lto"
  k=0
  for t in 01_tennis_ball 02_cuboid 03_apple; do
    sed 's#"\.\./\.\./assets/#"../../../../assets/#' "scenes/piper_real/$t.toml" > "$sroot/piper_lto/0${k}_${t#0?_}.toml"
    cp "scenes/piper_real/$t.init.json" "$sroot/piper_lto/"
    k=$((k + 1))
  done
  rm -rf "$DEMOS/other_piper.tmp"
  timed collect_other_piper $bin/collect --suite piper_lto --scenes-root "$sroot" --per-task "$PER_TASK" \
      --max-attempts $(( PER_TASK * 2 > 200 ? PER_TASK * 2 : 200 )) --seed 2000 --images --out "$DEMOS/other_piper.tmp"
  mv "$DEMOS/other_piper.tmp" "$DEMOS/other_piper"
fi
[ -n "$COLLECT_ONLY" ] && exit 0
n_ft=$(ls -d "$FT_DATA"/ep_* | wc -l)
[ "$n_ft" -le 50 ] || { echo "$FT_DATA holds $n_ft > 50 episodes"; exit 1; }
# The pretraining set: hard links of the three parts, renumbered.
if [ ! -d "$PRE_DATA" ]; then
  rm -rf "$PRE_DATA.tmp"; mkdir -p "$PRE_DATA.tmp"
  i=0
  for part in spatial other_piper new_piper; do
    for ep in "$DEMOS/$part"/ep_*; do
      cp -al "$ep" "$(printf '%s/ep_%06d' "$PRE_DATA.tmp" "$i")"; i=$((i + 1))
    done
  done
  mv "$PRE_DATA.tmp" "$PRE_DATA"
fi
# The point of the round: no target-task demonstration in pretraining (exact task id).
if grep -l '"task_id": "piper_red_cube"' "$PRE_DATA"/ep_*/episode.json | grep -q .; then
  echo "pretraining set $PRE_DATA holds piper_red_cube episodes"; exit 1
fi
grep -h '"task_id"' "$PRE_DATA"/ep_*/episode.json | sort | uniq -c | tee "$OUT/pretrain_set.txt"
[ "$STOP_AFTER" = collect ] && exit 0

# 3. Pretraining (round 4's settings) and the base alone.
stage pretrain pretrain --data "$PRE_DATA" --preset small $PRE_FLAGS --steps "$PRE_STEPS" --lr 5e-4 \
    --warmup 200 --checkpoint-every 250 --seed 0 $TRAIN_FLAGS
[ "$BASE_EVAL" = 1 ] && evaluate eval_base_piper "$OUT/pretrain/checkpoint" "$BASE_EPISODES" 100
[ "$STOP_AFTER" = pretrain ] && exit 0

# 4. Fine-tunes on the 50 red-cube demonstrations (round 5's `merge` statistics), each on the 50
# held-out seeds 100-149 and 20 of its own fine-tuning layouts. To use the wall clock, a second
# instance can run beside the first once the base is trained (pretrain/DONE), with disjoint VARIANTS:
#   VARIANTS=lora experiments/learned_round6.sh &
#   VARIANTS=patch FLOOR=0 BASE_EVAL=0 experiments/learned_round6.sh
for v in $VARIANTS; do
  case $v in
    lora) extra=() ;;
    patch) extra=(--also-train patch_embed) ;;
    *) echo "unknown variant $v"; exit 1 ;;
  esac
  stage "ft_$v" finetune --data "$FT_DATA" --base "$OUT/pretrain/checkpoint" --adapter lora \
      --steps "$FT_STEPS" --lr "$FT_LR" --warmup 100 --checkpoint-every 250 --seed "$FT_SEED" $TRAIN_FLAGS \
      --norm-stats merge "${extra[@]}"
  evaluate "eval_${v}_held" "$OUT/ft_$v/checkpoint" "$EVAL_EPISODES" 100
  evaluate "eval_${v}_own" "$OUT/ft_$v/checkpoint" 20 5000
done

# 5. Expert and open-loop replay of demos 5000-5002 on the held-out seeds (physics only).
[ "$FLOOR" = 1 ] || exit 0
evaluate expert_piper "" "$EVAL_EPISODES" 100
for src in 5000 5001 5002; do
  evaluate "replay_piper_$src" "" "$EVAL_EPISODES" 100 --replay-demo "$src"
done
