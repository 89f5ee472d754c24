#!/usr/bin/env python3
"""Round 10 table (issue 11): round 6's leave-target-out recipe with three and six times the
pretraining data and longer pretraining (experiments/learned_round10.sh), each base alone and
fine-tuned with LoRA, beside the expert, the open-loop replay floor and round 7's LoRA row, with
95 % Wilson intervals, failure counts, flow losses and CPU minutes (pretraining + fine-tune).

Usage: experiments/summarise_round10.py [R10_DIR] [R6_DIR] [R7_DIR]
(default runs/learned/r10 runs/learned/r6 runs/learned/r7); prints markdown, writes R10_DIR/summary.json."""
import json, os, sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "lib"))
from learned_tables import cell, cpu, floor_rows, flow_tail, load, minutes, near_misses, no_lift, variant_rows, print_table  # noqa: E402

r10 = sys.argv[1] if len(sys.argv) > 1 else "runs/learned/r10"
r6 = sys.argv[2] if len(sys.argv) > 2 else "runs/learned/r6"
r7 = sys.argv[3] if len(sys.argv) > 3 else "runs/learned/r7"
DATA = {"x3": "1,513 episodes (3x), 8000 steps", "x3stem": "1,513 episodes (3x), 8000 steps, stem 32",
        "x3_16k": "1,513 episodes (3x), 16000 steps", "x3_16kstem": "1,513 episodes (3x), 16000 steps, stem 32",
        "x6_16k": "6x round 6's, 16000 steps", "x6_16kstem": "6x round 6's, 16000 steps, stem 32"}
rows, summary = floor_rows(r6), {}
h7 = load(os.path.join(r7, "eval_lora_held.jsonl"))
if h7 is not None:
    rows.append(("round 7 base + LoRA (`r7/eval_lora_held.jsonl`; another VM's CPU-minutes)", "542 episodes, 5500 steps", "-",
                 cell(load(os.path.join(r7, "eval_lora_own.jsonl"))), cell(h7), no_lift(h7), near_misses(h7),
                 flow_tail(os.path.join(r7, "ft_lora")), minutes(cpu(r6, "pretrain"), cpu(r7, "pretrain"), cpu(r7, "ft_lora"))))
for v in DATA:
    vr, entry = variant_rows(os.path.join(r10, v), f"r10 `{v}`", f"r10/{v}", DATA[v])
    rows += vr
    if entry is not None:
        summary[v] = entry
print_table([
    "policy",
    "pretraining",
    "held-out 100-119 (base alone)",
    "own fine-tuning layouts 5000-5019",
    "held-out 100-149",
    "failures: no lift / lift + misplace",
    "of which misplaced within 3-4 cm",
    "flow loss (first 50 / last 100 steps of the stage)",
    "CPU-minutes (pretrain + fine-tune)",
], rows)
if os.path.isdir(r10):
    json.dump(summary, open(os.path.join(r10, "summary.json"), "w"), indent=1)
