#!/usr/bin/env bash
# Issue 11, round 7: the round-6 leave-target-out base, trained longer. Round 6's base (4000
# steps on 502 episodes) ended at flow loss 0.088 (mean of its last 100 steps; 0.087-0.089 over
# its last 600, at the end of its cosine; round 4's base, 4000 steps on 217 episodes: 0.054),
# and its LoRA fine-tune solved 25/50 held-out
# red-cube episodes, failing mostly at the placement. Here round 6's pretraining is continued
# from its last checkpoint (`train --resume`: weights, EMA, AdamW moments and RNG restored) to
# PRE_STEPS. On resume only the stopping point changes, so the cosine schedule is re-evaluated
# on the longer horizon: at step 4000 the LR steps back up from 5e-5 to ~2.7e-4 and decays to
# 5e-5 again at PRE_STEPS (a warm restart; see PRE_FIRST below for the one change of horizon
# made while it ran). The pretraining set is round 6's (runs/demos/r6/pretrain: no
# piper_red_cube episode; checked again below).
#
# Then: the base alone (BASE_EPISODES held-out episodes), and round 6's LoRA fine-tune on the 50
# red-cube demonstrations (seeds 5000-5049, `--norm-stats merge`) in VARIANTS, each on the 50
# held-out seeds 100-149 and OWN_EPISODES of its own fine-tuning layouts (5000-); optionally
# evaluation-time temporal ensembling (TE_VARIANTS; `r6lora` = round 6's committed LoRA).
#
# Variants: `lora` (round 6's: vlm_rank 8, expert_rank 16), `lora_r2x` (ranks 16 / 32),
# `patch` (+ --also-train patch_embed); a suffix `_sN` sets the training seed N (default 0), a
# prefix `r6base_` fine-tunes round 6's base instead of this round's (e.g. `r6base_lora_r2x`).
#
# Round 6's base and data are reused when present (runs/learned/r6/pretrain/checkpoint with its
# optimizer state, runs/demos/r6/pretrain, runs/demos/piper_clean); otherwise round 6's script
# re-creates them deterministically into $OUT/r6_base. CPU seconds (user + sys) of every stage
# go to $OUT/cpu.tsv; the budget is round 6's pretraining (R6_BASE/cpu.tsv) + the continuation
# + one fine-tune. Resumable: finished stages are skipped, an interrupted training continues
# from its last checkpoint.
#
#   OUT=runs/learned/r7 PRE_STEPS=5500 FT_STEPS=1500 VARIANTS="lora lora_r2x" experiments/learned_round7.sh
#   OUT=runs/learned/r7 OWN_EPISODES=0 VARIANTS="lora_s1 lora_s2" experiments/learned_round7.sh   # seeds 1, 2
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-runs/learned/r7}
R6=${R6:-runs/learned/r6}                 # round 6's folder (its committed LoRA checkpoint)
R6_BASE=${R6_BASE:-$R6}                   # where round 6's pretraining checkpoint lives
PRE_DATA=${PRE_DATA:-runs/demos/r6/pretrain}
FT_DATA=${FT_DATA:-runs/demos/piper_clean}
PRE_STEPS=${PRE_STEPS:-5500}
FT_STEPS=${FT_STEPS:-1500}
EVAL_EPISODES=${EVAL_EPISODES:-50}
BASE_EPISODES=${BASE_EPISODES:-20}
OWN_EPISODES=${OWN_EPISODES:-20}
VARIANTS=${VARIANTS-lora lora_r2x}
TE_VARIANTS=${TE_VARIANTS-r6lora}            # e.g. "r6lora lora": + --temporal-ensemble $TE_M
TE_M=${TE_M:-0.1}
PRE_FLAGS=${PRE_FLAGS:---image-size 64 --patch-size 16 --resize-with-pad}
TRAIN_FLAGS=${TRAIN_FLAGS:---schedule cosine --ema-decay 0.99 --epoch-shuffle --crop-scale 1.0}
STOP_AFTER=${STOP_AFTER:-}                # "pretrain": stop after the pretraining
BASE_EVAL=${BASE_EVAL:-1}                 # 0: skip the base's evaluation (a second instance)
PRETRAIN=${PRETRAIN:-1}                   # 0: no pretraining (r6base_ variants only)
R6_RERUN=${R6_RERUN:-1}                   # 0: skip re-evaluating round 6's committed LoRA
bin=target/release
target_scene=scenes/piper_red_cube.toml
mkdir -p "$OUT"
. experiments/lib/stages.sh # (the script has cd-ed to the repository root)

# Round 6's committed LoRA re-evaluated with this code (the renderer's level of detail, on by
# default since round 6's evaluations, changes a few pixels), and with evaluation-time temporal
# ensembling (evaluation only, cheap checks).
if [ "$R6_RERUN" = 1 ]; then
  evaluate_target eval_r6lora_held "$R6/ft_lora/checkpoint" "$EVAL_EPISODES" 100
fi
for v in $TE_VARIANTS; do
  if [ "$v" = r6lora ]; then
    evaluate_target "eval_r6lora_te${TE_M}_held" "$R6/ft_lora/checkpoint" "$EVAL_EPISODES" 100 \
        --temporal-ensemble "$TE_M"
  fi
done

# 0. Round 6's base (with its optimizer state, for --resume) and data; else round 6's script.
if [ ! -f "$R6_BASE/pretrain/checkpoint/optimizer.safetensors" ] || [ ! -d "$PRE_DATA" ] || [ ! -d "$FT_DATA" ]; then
  R6_BASE=$OUT/r6_base
  OUT=$R6_BASE DEMOS="$(dirname "$PRE_DATA")" PRE_DATA="$PRE_DATA" FT_DATA="$FT_DATA" \
      STOP_AFTER=pretrain BASE_EVAL=0 experiments/learned_round6.sh
fi
n_ft=$(ls -d "$FT_DATA"/ep_* | wc -l)
[ "$n_ft" -le 50 ] || { echo "$FT_DATA holds $n_ft > 50 episodes"; exit 1; }
if grep -l '"task_id": "piper_red_cube"' "$PRE_DATA"/ep_*/episode.json | grep -q .; then
  echo "pretraining set $PRE_DATA holds piper_red_cube episodes"; exit 1
fi

# 1. Continue round 6's pretraining to PRE_STEPS (a copy, so that round 6's folder stays as it was).
# PRETRAIN=0 skips this part and the base's evaluation: for a second instance that only
# fine-tunes round 6's base (`r6base_` variants) while the first one pretrains.
if [ "$PRETRAIN" = 1 ]; then
if [ ! -d "$OUT/pretrain" ]; then
  rm -rf "$OUT/pretrain.tmp"; cp -r "$R6_BASE/pretrain" "$OUT/pretrain.tmp"; rm -f "$OUT/pretrain.tmp/DONE"
  mv "$OUT/pretrain.tmp" "$OUT/pretrain"
fi
pre_args=(--data "$PRE_DATA" --preset small $PRE_FLAGS --lr 5e-4 --warmup 200 --checkpoint-every 250
    --seed 0 $TRAIN_FLAGS)
# As run here (the shared machine ran at a third of the planned speed): resumed towards an
# 8000-step horizon and stopped after its step-4750 checkpoint, resumed towards 6000 and stopped
# after step 5250, then resumed to PRE_STEPS=5500; so the cosine horizon changed twice (LR
# 2.2e-4 -> 1.0e-4 at step 4750, 6.8e-5 -> 5.2e-5 at 5250). `train` has no stop option: each
# part is stopped once the checkpoint of its step is written (the next step's metrics line
# comes after the save) and the metrics lines after it are dropped. PRE_FIRST="" runs straight
# to PRE_STEPS.
PRE_FIRST=${PRE_FIRST-8000:4750 6000:5250}
ckpt_step() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["step"])' "$1/checkpoint/train_state.json"; }
last_step() { tail -1 "$1/metrics.jsonl" | python3 -c 'import json,sys; print(json.loads(sys.stdin.read())["step"])'; }
stop_after_checkpoint() { # run dir, step, then the train command
  local dir=$1 at=$2; shift 2
  "$@" & local pid=$!
  while kill -0 "$pid" 2>/dev/null; do
    if [ "$(ckpt_step "$dir")" = "$at" ] && [ "$(last_step "$dir")" -gt "$at" ]; then kill "$pid"; break; fi
    sleep 1
  done
  wait "$pid" || true
  python3 -c 'import json,sys; p=sys.argv[1]; l=[x for x in open(p) if json.loads(x)["step"] <= int(sys.argv[2])]; open(p, "w").writelines(l)' "$dir/metrics.jsonl" "$at"
}
export -f ckpt_step last_step stop_after_checkpoint
for cut in $PRE_FIRST; do # HORIZON:STOP, in order
  if [ ! -f "$OUT/pretrain/DONE" ] && [ "$(ckpt_step "$OUT/pretrain")" -lt "${cut#*:}" ]; then
    timed pretrain bash -c 'stop_after_checkpoint "$@"' _ "$OUT/pretrain" "${cut#*:}" \
        $bin/train pretrain "${pre_args[@]}" --steps "${cut%:*}" --out "$OUT/pretrain" --resume
  fi
done
stage pretrain pretrain "${pre_args[@]}" --steps "$PRE_STEPS"
if [ "$BASE_EVAL" = 1 ]; then
  evaluate_target eval_base_piper "$OUT/pretrain/checkpoint" "$BASE_EPISODES" 100
fi
fi
[ "$STOP_AFTER" = pretrain ] && exit 0

# 2. Fine-tunes (round 6's settings unless the variant says otherwise). To use the wall clock,
# a second instance can run beside the first once the base is trained, with disjoint VARIANTS
# and BASE_EVAL=0.
for v in $VARIANTS; do
  seed=0
  [[ $v =~ _s([0-9]+)$ ]] && seed=${BASH_REMATCH[1]}
  base=$OUT/pretrain/checkpoint
  kind=${v%_s[0-9]*}
  if [[ $kind == r6base_* ]]; then base=$R6_BASE/pretrain/checkpoint; kind=${kind#r6base_}; fi
  case $kind in
    lora) extra=() ;;
    lora_r2x) extra=(--vlm-rank 16 --expert-rank 32) ;;
    patch) extra=(--also-train patch_embed) ;;
    *) echo "unknown variant $v"; exit 1 ;;
  esac
  stage "ft_$v" finetune --data "$FT_DATA" --base "$base" --adapter lora \
      --steps "$FT_STEPS" --lr 5e-4 --warmup 100 --checkpoint-every 250 --seed "$seed" $TRAIN_FLAGS \
      --norm-stats merge "${extra[@]}"
  evaluate_target "eval_${v}_held" "$OUT/ft_$v/checkpoint" "$EVAL_EPISODES" 100
  if [ "$OWN_EPISODES" -gt 0 ]; then
    evaluate_target "eval_${v}_own" "$OUT/ft_$v/checkpoint" "$OWN_EPISODES" 5000
  fi
  if [[ " $TE_VARIANTS " == *" $v "* ]]; then
    evaluate_target "eval_${v}_te${TE_M}_held" "$OUT/ft_$v/checkpoint" "$EVAL_EPISODES" 100 \
        --temporal-ensemble "$TE_M"
  fi
done
