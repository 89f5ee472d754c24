#!/usr/bin/env python3
"""Round 5 table (issue 11): every fine-tune variant of experiments/learned_round5.sh beside the
expert, the open-loop replay floor, round 4's base alone and round 4's fine-tune, with 95 % Wilson
intervals, the mean |yaw action| of the rollouts, the fine-tune's flow loss and its CPU seconds.

Usage: experiments/summarise_round5.py [R5_DIR] [R4_DIR] [R3_DIR]
(default runs/learned/r5 runs/learned/r4_lto runs/learned/r3); prints markdown, writes
R5_DIR/summary.json."""
import json, math, os, sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "lib"))
from learned_tables import cell, cpu, flow_tail, load, wilson, yaw  # noqa: E402

r5 = sys.argv[1] if len(sys.argv) > 1 else "runs/learned/r5"
r4 = sys.argv[2] if len(sys.argv) > 2 else "runs/learned/r4_lto"
r3 = sys.argv[3] if len(sys.argv) > 3 else "runs/learned/r3"


def held50(d, name):
    rows = load(os.path.join(d, f"{name}_held50.jsonl"))
    return rows if rows is not None else None


rows = []
expert = load(os.path.join(r3, "expert_piper.jsonl"))
rows.append(("scripted expert (seeds 100-149)", None, None, cell(expert), yaw(expert), "-", "-"))
for s in (5000, 5001, 5002):
    rp = load(os.path.join(r3, f"replay_piper_{s}.jsonl"))
    rows.append((f"open-loop replay of demo {s}", None, None, cell(rp), yaw(rp), "-", "-"))
base = load(os.path.join(r4, "eval_base_piper.jsonl"))
pre_cpu = cpu(r4, "pretrain")
rows.append(("round 4 base alone (no red-cube demo in pretraining)", None, cell(base), None, yaw(base), "-",
             f"{pre_cpu:.0f}" if pre_cpu else "-"))
r4all = load(os.path.join(r4, "eval_lora_piper.jsonl"))
r4own = load(os.path.join(r4, "eval_lora_piper_seeds5000-5019.jsonl"))
ft4 = cpu(r4, "ft_lora_piper")
rows.append(("round 4 LoRA, `--norm-stats base` (control)", cell(r4own), cell(r4all[:20]) if r4all else "-",
             cell(r4all), yaw(r4all), flow_tail(os.path.join(r4, "ft_lora_piper")),
             f"{pre_cpu:.0f} + {ft4:.0f}" if ft4 else "-"))
summary = {}
names = sorted({f[3:] for f in os.listdir(r5) if f.startswith("ft_") and os.path.isdir(os.path.join(r5, f))}) \
    if os.path.isdir(r5) else []
for n in names:
    own = load(os.path.join(r5, f"{n}_own.jsonl"))
    held = load(os.path.join(r5, f"{n}_held.jsonl"))
    h50 = held50(r5, n)
    ftc = cpu(r5, f"ft_{n}")
    rows.append((f"r5 `{n}`", cell(own), cell(held), cell(h50), yaw(h50 or held),
                 flow_tail(os.path.join(r5, f"ft_{n}")),
                 f"{pre_cpu:.0f} + {ftc:.0f}" if ftc and pre_cpu else "-"))
    summary[n] = {k: (None if v is None else [sum(r["success"] for r in v), len(v)])
                  for k, v in (("own", own), ("held20", held), ("held50", h50))}
    summary[n]["finetune_cpu_s"] = ftc
print("| policy | own fine-tuning layouts 5000-5019 | held-out 100-119 | held-out 100-149 | mean \\|yaw action\\| | fine-tune flow loss (first 50 / last 100 steps) | CPU-s (pretrain + fine-tune) |")
print("|---|---|---|---|---|---|---|")
for r in rows:
    print("| " + " | ".join("-" if c is None else c for c in r) + " |")
if os.path.isdir(r5):
    json.dump(summary, open(os.path.join(r5, "summary.json"), "w"), indent=1)
