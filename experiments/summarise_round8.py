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
from learned_tables import cell, cpu, flow_means, flow_tail, load, minutes, no_lift  # noqa: E402

r8 = sys.argv[1] if len(sys.argv) > 1 else "runs/learned/r8"
r6 = sys.argv[2] if len(sys.argv) > 2 else "runs/learned/r6"
r7 = sys.argv[3] if len(sys.argv) > 3 else "runs/learned/r7"
IMAGE = {"px64": "64 x 64, 16 px patches (round 6's)", "px96": "96 x 96, 16 px patches",
         "stem": "64 x 64, hMLP stem (width 32), 16 px patches", "px96stem": "96 x 96, hMLP stem (width 32), 16 px patches"}


def near_misses(rows):
    """Lifted, put down off the plate, and within 3-4 cm of its centre."""
    if not rows:
        return "-"
    return str(sum(1 for r in rows if not r["success"]
                   and r["diagnostics"]["max_lift"] >= 0.03
                   and r["diagnostics"]["final_object_target_xy"] < 0.04))


def k_of(rows):
    return None if rows is None else [sum(r["success"] for r in rows), len(rows)]


rows, summary = [], {}
ex = load(os.path.join(r6, "expert_piper.jsonl"))
rows.append(("scripted expert (`r6/expert_piper.jsonl`)", "-", "-", "-", cell(ex), no_lift(ex), near_misses(ex), "-", "-"))
for s in (5000, 5001, 5002):
    rp = load(os.path.join(r6, f"replay_piper_{s}.jsonl"))
    rows.append((f"open-loop replay of demo {s} (`r6/replay_piper_{s}.jsonl`)", "-", "-", "-", cell(rp), no_lift(rp),
                 near_misses(rp), "-", "-"))
for d, label, secs in ((r6, "round 6 base + LoRA (`r6/eval_lora_held.jsonl`)", (cpu(r6, "pretrain"), cpu(r6, "ft_lora"))),
                       (r7, "round 7 base (5500 steps) + LoRA (`r7/eval_lora_held.jsonl`)",
                        (cpu(r6, "pretrain"), cpu(r7, "pretrain"), cpu(r7, "ft_lora")))):
    h = load(os.path.join(d, "eval_lora_held.jsonl"))
    if h is not None:
        rows.append((label, IMAGE["px64"], "-", cell(load(os.path.join(d, "eval_lora_own.jsonl"))), cell(h), no_lift(h),
                     near_misses(h), flow_tail(os.path.join(d, "ft_lora")), minutes(*secs)))
for v in ("px64", "px96", "stem", "px96stem"):
    d = os.path.join(r8, v)
    if not os.path.exists(os.path.join(d, "pretrain", "DONE")):
        continue
    pre = cpu(d, "pretrain")
    base = load(os.path.join(d, "eval_base_piper.jsonl"))
    rows.append((f"r8 `{v}` base alone (`r8/{v}/eval_base_piper.jsonl`)", IMAGE[v], cell(base), "-", "-", no_lift(base),
                 near_misses(base), flow_tail(os.path.join(d, "pretrain")), minutes(pre)))
    entry = {"pretrain_cpu_s": pre, "base": k_of(base)}
    if os.path.exists(os.path.join(d, "ft_lora", "DONE")):
        ft = cpu(d, "ft_lora")
        h = load(os.path.join(d, "eval_lora_held.jsonl"))
        own = load(os.path.join(d, "eval_lora_own.jsonl"))
        rows.append((f"**r8 `{v}` base + LoRA** (`r8/{v}/eval_lora_held.jsonl`)", IMAGE[v], "-", cell(own), cell(h),
                     no_lift(h), near_misses(h), flow_tail(os.path.join(d, "ft_lora")), minutes(pre, ft)))
        fm = flow_means(os.path.join(d, "ft_lora"))
        entry.update({"lora_held": k_of(h), "lora_own": k_of(own), "ft_cpu_s": ft,
                      "cpu_s": None if None in (pre, ft) else pre + ft,
                      "ft_flow": None if fm is None else [round(x, 4) for x in fm]})
    summary[v] = entry
print("| policy | image path | held-out 100-119 (base alone) | own fine-tuning layouts 5000-5019 | held-out 100-149 | failures: no lift / lift + misplace | of which misplaced within 3-4 cm | flow loss (first 50 / last 100 steps of the stage) | CPU-minutes (pretrain + fine-tune) |")
print("|---|---|---|---|---|---|---|---|---|")
for r in rows:
    print("| " + " | ".join(r) + " |")
if os.path.isdir(r8):
    json.dump(summary, open(os.path.join(r8, "summary.json"), "w"), indent=1)
