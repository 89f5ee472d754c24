#!/usr/bin/env bash
# Issue 14's benchmark set, run back to back on an otherwise idle machine (nothing else running):
# (1) ours vs PyTorch eager (torch_minivla.py compare: paired rounds of `bench_policy --adapters
# lora` and the torch bench, torch at 1 thread and with a random base after each round),
# (2) one round with torch.compile, (3) PhaseLoRA vs LoRA overhead, three `bench_policy` runs,
# (4) both sides at 1 thread. Writes runs/benchmarks/*_$DAY.* ; load averages are logged.
#   DAY=2026-12-24 experiments/bench_issue14.sh
set -euo pipefail
cd "$(dirname "$0")/.."
DAY=${DAY:-$(date -u +%F)}
B=runs/benchmarks
T=${TORCH_BENCH:-../shared/bench/torch_minivla.py}
PY=${PY:-python3}
load() { cut -d' ' -f1-3 /proc/loadavg; }
echo "start $(date -u +%T) load $(load)"
$PY "$T" compare --rounds 3 --runs 21 --no-compile --out "$B/torch_compare_$DAY.json" > "$B/torch_compare_$DAY.log" 2>&1
echo "compare done $(date -u +%T) load $(load)"
for i in 1 2 3; do
  l=$(load)
  j=$(target/release/bench_policy --adapters lora,phaselora,phaselora:no_overlap,random_descriptors --runs 41 | tail -1)
  echo "{\"run\": $i, \"load_before\": \"$l\", \"load_after\": \"$(load)\", \"at\": \"$(date -u +%T)\", \"bench\": $j}" >> "$B/phaselora_overhead_$DAY.jsonl"
done
echo "overhead done $(date -u +%T) load $(load)"
for i in 1 2 3; do
  r=$(RAYON_NUM_THREADS=1 target/release/bench_policy --adapters lora --runs 21 | tail -1)
  t=$($PY "$T" bench --threads 1 --runs 21 | tail -1)
  echo "{\"round\": $i, \"ours_1thread\": $r, \"torch_1thread\": $t}" >> "$B/one_thread_$DAY.jsonl"
done
echo "one-thread done $(date -u +%T) load $(load)"
$PY "$T" compare --rounds 1 --runs 21 --timeout 400 --out "$B/torch_compile_$DAY.json" > "$B/torch_compile_$DAY.log" 2>&1 || echo "compile round failed (see log)"
echo "end $(date -u +%T) load $(load)"
