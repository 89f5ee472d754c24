#!/usr/bin/env bash
# Paired old/new A/B of the PhaseLoRA training-step overhead (issue 14), alternated.
# Usage: phaselora_overhead_ab_2026-12-22.sh OLD_BIN NEW_BIN PAIRS OUT.jsonl
# Each line: {"binary": old|new, "pair": i, "load_before": "<1-min load avg>", ...bench_policy JSON}
set -euo pipefail
old=$1 new=$2 pairs=$3 out=$4
adapters=lora,phaselora,phaselora:no_overlap,random_descriptors
for i in $(seq 1 "$pairs"); do
  for which in old new; do
    bin=$old; [ "$which" = new ] && bin=$new
    load=$(cut -d' ' -f1 /proc/loadavg)
    json=$("$bin" --adapters "$adapters" --runs 41 | tail -1)
    load_after=$(cut -d' ' -f1 /proc/loadavg)
    echo "{\"binary\": \"$which\", \"pair\": $i, \"load_before\": $load, \"load_after\": $load_after, \"at\": \"$(date -u +%H:%M:%S)\", \"bench\": $json}" >> "$out"
    python3 -c "
import json,sys
d=json.loads(open('$out').read().splitlines()[-1])
r=d['bench']['results']
print(d['binary'], d['pair'], 'load', d['load_before'], d['load_after'], 'lora %.1f ms' % r['lora']['train_step_ms'], 'phaselora/lora %.3f' % r['phaselora']['train_step_vs_lora_paired'], 'no_overlap %.3f' % r['phaselora:no_overlap']['train_step_vs_lora_paired'], 'random %.3f' % r['random_descriptors']['train_step_vs_lora_paired'], 'infer %.3f' % r['phaselora']['infer_chunk_vs_lora_paired'])
"
  done
done
