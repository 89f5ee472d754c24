#!/usr/bin/env python3
"""Round 9 table (issue 11): the LoRA fine-tune's steps and peak LR on one round-8 base
(experiments/learned_round9.sh), each on the 50 held-out seeds 100-149 and 20 of its own
fine-tuning layouts, with 95 % Wilson intervals, failure counts, flow losses and CPU minutes
(the base's pretraining + the fine-tune).

Usage: experiments/summarise_round9.py [R9_DIR] (default runs/learned/r9); prints markdown,
writes R9_DIR/summary.json."""
import json, os, sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "lib"))
from learned_tables import cell, cpu, flow_means, flow_tail, k_of, load, minutes, near_misses, no_lift, print_table  # noqa: E402

r9 = sys.argv[1] if len(sys.argv) > 1 else "runs/learned/r9"
SETTINGS = {"ft1500": (1500, "5e-4"), "ft1500s1": (1500, "5e-4, training seed 1"),
            "ft1500s2": (1500, "5e-4, training seed 2"), "ft4500": (4500, "5e-4"), "lr1e3": (1500, "1e-3"),
            "ft4500lr1e3": (4500, "1e-3"), "ft4500lr2e3": (4500, "2e-3")}


rows, summary = [], {}
for name in sorted(os.listdir(r9)) if os.path.isdir(r9) else []:
    d = os.path.join(r9, name)
    if not os.path.exists(os.path.join(d, "ft_lora", "DONE")):
        continue
    base, _, v = name.rpartition("_")
    steps, lr = SETTINGS.get(v, ("?", "?"))
    h = load(os.path.join(d, "eval_lora_held.jsonl"))
    own = load(os.path.join(d, "eval_lora_own.jsonl"))
    pre, ft = cpu(d, "pretrain"), cpu(d, "ft_lora")
    src = open(os.path.join(d, "base.txt")).read().strip() if os.path.exists(os.path.join(d, "base.txt")) else "?"
    rows.append((f"`{src}` + LoRA, **{steps} steps, LR {lr}** (`{os.path.relpath(d, 'runs/learned')}`)", cell(own), cell(h), no_lift(h),
                 near_misses(h), flow_tail(os.path.join(d, "ft_lora")), minutes(pre, ft)))
    fm = flow_means(os.path.join(d, "ft_lora"))
    summary[name] = {"base": src, "steps": steps, "lr": lr, "held": k_of(h), "own": k_of(own),
                     "cpu_s": None if None in (pre, ft) else pre + ft,
                     "ft_flow": None if fm is None else [round(x, 4) for x in fm]}
print_table([
    "policy",
    "own fine-tuning layouts 5000-5019",
    "held-out 100-149",
    "failures: no lift / lift + misplace",
    "of which misplaced within 3-4 cm",
    "fine-tune flow loss (first 50 / last 100 steps)",
    "CPU-minutes (pretrain + fine-tune)",
], rows)
if os.path.isdir(r9):
    json.dump(summary, open(os.path.join(r9, "summary.json"), "w"), indent=1)
