#!/usr/bin/env python3
"""Round 6 table (issue 11): the round-6 leave-target-out base (experiments/learned_round6.sh)
alone and fine-tuned, beside the expert, the open-loop replay floor and rounds 4-5's rows on
round 4's base, with 95 % Wilson intervals, failure counts (no lift: max lift < 3 cm), the mean
|yaw action| of the rollouts, the fine-tune's flow loss and CPU minutes.

Usage: experiments/summarise_round6.py [R6_DIR] [R5_DIR] [R4_DIR] [R3_DIR]
(default runs/learned/r6 runs/learned/r5 runs/learned/r4_lto runs/learned/r3); prints markdown,
writes R6_DIR/summary.json. The expert and replay rows are R6_DIR's files when they exist,
else round 3's (measured before issue 9's simulator changes)."""
import json, math, os, sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "lib"))
from learned_tables import cell, cpu, flow_tail, load, minutes, no_lift, wilson, yaw  # noqa: E402

r6 = sys.argv[1] if len(sys.argv) > 1 else "runs/learned/r6"
r5 = sys.argv[2] if len(sys.argv) > 2 else "runs/learned/r5"
r4 = sys.argv[3] if len(sys.argv) > 3 else "runs/learned/r4_lto"
r3 = sys.argv[4] if len(sys.argv) > 4 else "runs/learned/r3"


def first(*paths):
    for p in paths:
        rows = load(p)
        if rows is not None:
            return rows, p
    return None, None


rows, summary = [], {}
ex, ex_p = first(os.path.join(r6, "expert_piper.jsonl"), os.path.join(r3, "expert_piper.jsonl"))
rows.append((f"scripted expert (`{ex_p}`)", "-", "-", cell(ex), no_lift(ex), yaw(ex), "-", "-"))
for s in (5000, 5001, 5002):
    rp, rp_p = first(os.path.join(r6, f"replay_piper_{s}.jsonl"), os.path.join(r3, f"replay_piper_{s}.jsonl"))
    rows.append((f"open-loop replay of demo {s} (`{rp_p}`)", "-", "-", cell(rp), no_lift(rp), yaw(rp), "-", "-"))
pre4 = cpu(r4, "pretrain")
b4 = load(os.path.join(r4, "eval_base_piper.jsonl"))
rows.append(("round 4 base alone", "-", cell(b4), "-", no_lift(b4), yaw(b4), "-", minutes(pre4)))
for name, label in (("merge", "LoRA"), ("merge_patch", "LoRA + patch embedding"), ("merge_full", "full fine-tuning (not LoRA)")):
    own = load(os.path.join(r5, f"{name}_own.jsonl"))
    h = load(os.path.join(r5, f"{name}_held50.jsonl"))
    rows.append((f"round 4 base + {label} (r5 `{name}`)", cell(own), "-", cell(h), no_lift(h), yaw(h),
                 flow_tail(os.path.join(r5, f"ft_{name}")), minutes(pre4, cpu(r5, f"ft_{name}"))))
pre6 = cpu(r6, "pretrain")
b6 = load(os.path.join(r6, "eval_base_piper.jsonl"))
rows.append(("**round 6 base alone**", "-", cell(b6), "-", no_lift(b6), yaw(b6), "-", minutes(pre6) if pre6 else "-"))
summary["base"] = None if b6 is None else [sum(r["success"] for r in b6), len(b6)]
summary["pretrain_cpu_s"] = pre6
for v, label in (("lora", "LoRA"), ("patch", "LoRA + patch embedding")):
    own = load(os.path.join(r6, f"eval_{v}_own.jsonl"))
    h = load(os.path.join(r6, f"eval_{v}_held.jsonl"))
    ft = cpu(r6, f"ft_{v}")
    if not os.path.exists(os.path.join(r6, f"ft_{v}", "DONE")):
        continue  # not run, or a partial run (its CPU-s stay in cpu.tsv)
    rows.append((f"**round 6 base + {label}** (`r6/ft_{v}`)", cell(own), "-", cell(h), no_lift(h), yaw(h),
                 flow_tail(os.path.join(r6, f"ft_{v}")), minutes(pre6, ft) if pre6 and ft else "-"))
    summary[v] = {k: (None if x is None else [sum(r["success"] for r in x), len(x)])
                  for k, x in (("own", own), ("held50", h))}
    summary[v]["finetune_cpu_s"] = ft
print("| policy | own fine-tuning layouts 5000-5019 | held-out 100-119 | held-out 100-149 | failures: no lift / lift + misplace | mean \\|yaw action\\| | fine-tune flow loss (first 50 / last 100 steps) | CPU-minutes (pretrain + fine-tune) |")
print("|---|---|---|---|---|---|---|---|")
for r in rows:
    print("| " + " | ".join(r) + " |")
if os.path.isdir(r6):
    json.dump(summary, open(os.path.join(r6, "summary.json"), "w"), indent=1)
