#!/usr/bin/env python3
"""Round 8 table (issue 11): round 6's leave-target-out recipe with only the image path changed
(experiments/learned_round8.sh: px64 = round 6's 64 x 64 / 16 px patches, px96 = 96 x 96 / 16,
stem = 64 / 16 + the hMLP convolutional stem of width 32, px96stem = both), each base alone and
fine-tuned with LoRA, beside the expert, the open-loop replay floor and rounds 6-7's LoRA rows,
with 95 % Wilson intervals, failure counts (no lift: max lift < 3 cm; lift + misplace, of which
within 3-4 cm of the plate centre), flow losses and CPU minutes (pretraining + fine-tune).

Usage: experiments/summarise_round8.py [R8_DIR] [R6_DIR] [R7_DIR]
(default runs/learned/r8 runs/learned/r6 runs/learned/r7); prints markdown, writes R8_DIR/summary.json."""
import json, os, sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "lib"))
from learned_tables import cell, cpu, floor_rows, flow_tail, load, minutes, near_misses, no_lift, variant_rows, print_table  # noqa: E402

r8 = sys.argv[1] if len(sys.argv) > 1 else "runs/learned/r8"
r6 = sys.argv[2] if len(sys.argv) > 2 else "runs/learned/r6"
r7 = sys.argv[3] if len(sys.argv) > 3 else "runs/learned/r7"
IMAGE = {"px64": "64 x 64, 16 px patches (round 6's)", "px96": "96 x 96, 16 px patches",
         "stem": "64 x 64, hMLP stem (width 32), 16 px patches", "px96stem": "96 x 96, hMLP stem (width 32), 16 px patches"}


rows, summary = floor_rows(r6), {}
for d, label, secs in ((r6, "round 6 base + LoRA (`r6/eval_lora_held.jsonl`)", (cpu(r6, "pretrain"), cpu(r6, "ft_lora"))),
                       (r7, "round 7 base (5500 steps) + LoRA (`r7/eval_lora_held.jsonl`)",
                        (cpu(r6, "pretrain"), cpu(r7, "pretrain"), cpu(r7, "ft_lora")))):
    h = load(os.path.join(d, "eval_lora_held.jsonl"))
    if h is not None:
        rows.append((label, IMAGE["px64"], "-", cell(load(os.path.join(d, "eval_lora_own.jsonl"))), cell(h), no_lift(h),
                     near_misses(h), flow_tail(os.path.join(d, "ft_lora")), minutes(*secs)))
for v in ("px64", "px96", "stem", "px96stem"):
    vr, entry = variant_rows(os.path.join(r8, v), f"r8 `{v}`", f"r8/{v}", IMAGE[v])
    rows += vr
    if entry is not None:
        summary[v] = entry
print_table([
    "policy",
    "image path",
    "held-out 100-119 (base alone)",
    "own fine-tuning layouts 5000-5019",
    "held-out 100-149",
    "failures: no lift / lift + misplace",
    "of which misplaced within 3-4 cm",
    "flow loss (first 50 / last 100 steps of the stage)",
    "CPU-minutes (pretrain + fine-tune)",
], rows)
if os.path.isdir(r8):
    json.dump(summary, open(os.path.join(r8, "summary.json"), "w"), indent=1)
