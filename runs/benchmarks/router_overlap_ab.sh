#!/bin/sh
# Issue 14, PhaseLoRA vs LoRA with and without the router overlap (kernels/router_overlap.rs):
# alternating runs of `bench_policy --adapters lora,phaselora,random_descriptors --runs RUNS`
# with PHASELORA_ROUTER_OVERLAP=1 (default) and =0, one JSON line per run (bench_policy's last
# line plus the switch and the 1-minute load average before and after).
# Usage: sh runs/benchmarks/router_overlap_ab.sh PAIRS RUNS OUT.jsonl   (from the worktree root)
pairs=${1:-3}; runs=${2:-21}; out=${3:-runs/benchmarks/router_overlap_ab.jsonl}
: > "$out"
i=0
while [ "$i" -lt "$pairs" ]; do
  for o in 1 0; do
    l0=$(cut -d' ' -f1 /proc/loadavg)
    j=$(PHASELORA_ROUTER_OVERLAP=$o nice target/release/bench_policy \
        --adapters lora,phaselora,random_descriptors --runs "$runs" 2>/dev/null | tail -1)
    l1=$(cut -d' ' -f1 /proc/loadavg)
    echo "{\"router_overlap\":$o,\"pair\":$i,\"load_before\":$l0,\"load_after\":$l1,\"bench\":$j}" >> "$out"
  done
  i=$((i + 1))
done
