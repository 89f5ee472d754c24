#!/usr/bin/env bash
# Episodes per minute of `eval` on LIBERO-Spatial (issue 10's bench): the goal-driven expert and
# a `small` policy, one episode in flight (--envs 1) against four (--envs 4), alternated, RUNS
# rounds; every task at init state 0 (10 episodes per run). The policy is a `small` checkpoint
# pretrained 30 steps on one expert demonstration per Spatial task (collected here): untrained,
# so its episodes run to the 220-step limit; the rate is that of full-length episodes.
# Usage: experiments/bench_eval.sh [OUT_JSONL] (default runs/benchmarks/eval_episodes_per_min.jsonl)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-runs/benchmarks/eval_episodes_per_min.jsonl}
RUNS=${RUNS:-3}
WORK=${WORK:-/tmp/bench_eval}
bin=target/release
cargo build --release --workspace --bins >&2
mkdir -p "$WORK" "$(dirname "$OUT")"
if [ ! -f "$WORK/pre/checkpoint/checkpoint.json" ]; then
  [ -d "$WORK/demos" ] || $bin/collect --suite libero_spatial --per-task 1 --images --out "$WORK/demos" >&2
  $bin/train pretrain --data "$WORK/demos" --preset small --image-size 64 --patch-size 16 \
      --resize-with-pad --steps 30 --out "$WORK/pre" >&2
fi
for r in $(seq 1 "$RUNS"); do
  for policy in expert "$WORK/pre/checkpoint"; do
    for envs in 1 4; do
      rm -rf "$WORK/out"
      line=$($bin/eval --suite libero_spatial --trials-per-task 1 --policy "$policy" --envs "$envs" \
          --out "$WORK/out" 2>/dev/null | tail -1)
      echo "{\"round\": $r, \"load\": \"$(cut -d' ' -f1-3 /proc/loadavg)\", \"result\": $line}" | tee -a "$OUT"
    done
  done
done
