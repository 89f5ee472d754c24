#!/usr/bin/env python3
"""Round 7 table (issue 11): round 6's leave-target-out base trained longer
(experiments/learned_round7.sh), alone and fine-tuned, beside the expert, the open-loop replay
floor and round 6's rows, with 95 % Wilson intervals, failure counts (no lift: max lift < 3 cm;
lift + misplace, of which within 3-4 cm of the plate centre), the pretraining and fine-tuning
flow losses and CPU minutes (round 6's pretraining + the continuation + the fine-tune).

Usage: experiments/summarise_round7.py [R7_DIR] [R6_DIR]
(default runs/learned/r7 runs/learned/r6); prints markdown, writes R7_DIR/summary.json."""
import json, os, sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "lib"))
from learned_tables import cell, cpu, flow_means, flow_tail, k_of, load, minutes, near_misses, no_lift  # noqa: E402

r7 = sys.argv[1] if len(sys.argv) > 1 else "runs/learned/r7"
r6 = sys.argv[2] if len(sys.argv) > 2 else "runs/learned/r6"
r6_base = r6 if cpu(r6, "pretrain") is not None else os.path.join(r7, "r6_base")


def pre_loss(d, upto):
    """Mean flow loss of the 100 pretraining steps before `upto` (from d/metrics.jsonl)."""
    p = os.path.join(d, "metrics.jsonl")
    if not os.path.exists(p):
        return "-"
    last = {}
    for l in open(p):
        m = json.loads(l)
        last[m["step"]] = m["flow"]
    v = [last[s] for s in range(upto - 99, upto + 1) if s in last]
    return f"{sum(v) / len(v):.3f}" if len(v) == 100 else "-"


pre6 = cpu(r6_base, "pretrain")
pre7 = cpu(r7, "pretrain")
rows, summary = [], {"r6_pretrain_cpu_s": pre6, "continuation_cpu_s": pre7}
ex = load(os.path.join(r6, "expert_piper.jsonl"))
rows.append(("scripted expert (`r6/expert_piper.jsonl`)", "-", "-", cell(ex), no_lift(ex), near_misses(ex), "-", "-", "-"))
for s in (5000, 5001, 5002):
    rp = load(os.path.join(r6, f"replay_piper_{s}.jsonl"))
    rows.append((f"open-loop replay of demo {s} (`r6/replay_piper_{s}.jsonl`)", "-", "-", cell(rp), no_lift(rp),
                 near_misses(rp), "-", "-", "-"))
b6 = load(os.path.join(r6, "eval_base_piper.jsonl"))
rows.append(("round 6 base alone (4000 steps)", "-", cell(b6), "-", no_lift(b6), near_misses(b6), pre_loss(os.path.join(r6_base, "pretrain"), 4000), "-",
             minutes(pre6)))
ft6 = cpu(r6, "ft_lora")
for name, label in (("r6/eval_lora_held", "round 6 base + LoRA (round 6's evaluation)"),
                    ("r7/eval_r6lora_held", "round 6 base + LoRA, re-evaluated with this code"),
                    ("r7/eval_r6lora_te0.1_held", "round 6 base + LoRA, `--temporal-ensemble 0.1`")):
    d, f = name.split("/")
    h = load(os.path.join(r6 if d == "r6" else r7, f + ".jsonl"))
    if h is None:
        continue
    own = load(os.path.join(r6, "eval_lora_own.jsonl")) if d == "r6" else None
    rows.append((f"{label} (`{name}.jsonl`)", "-" if own is None else cell(own), "-", cell(h), no_lift(h),
                 near_misses(h), pre_loss(os.path.join(r6_base, "pretrain"), 4000), flow_tail(os.path.join(r6, "ft_lora")), minutes(pre6, ft6)))
    summary[f.replace("eval_", "")] = k_of(h)
b7 = load(os.path.join(r7, "eval_base_piper.jsonl"))
steps7 = max((json.loads(l)["step"] for l in open(os.path.join(r7, "pretrain", "metrics.jsonl"))), default=0) \
    if os.path.exists(os.path.join(r7, "pretrain", "metrics.jsonl")) else 0
if b7 is not None:
    rows.append((f"**round 7 base alone** ({steps7} steps)", "-", cell(b7), "-", no_lift(b7), near_misses(b7),
                 pre_loss(os.path.join(r7, "pretrain"), steps7), "-", minutes(pre6, pre7)))
summary["base"] = k_of(b7)
summary["pretrain_steps"] = steps7
labels = {"lora": "LoRA (ranks 8 / 16)", "lora_r2x": "LoRA ranks 16 / 32", "patch": "LoRA + patch embedding"}
names = sorted(n[3:] for n in os.listdir(r7) if n.startswith("ft_")) if os.path.isdir(r7) else []
for v in names:
    if not os.path.exists(os.path.join(r7, f"ft_{v}", "DONE")):
        continue  # not run, or a partial run (its CPU-s stay in cpu.tsv)
    r6b = v.startswith("r6base_")
    base_v, _, seed = v.removeprefix("r6base_").partition("_s")
    label = labels.get(base_v, base_v) + (f", training seed {seed}" if seed else "")
    ft = cpu(r7, f"ft_{v}")
    base_label, secs = ("round 6 base", (pre6, ft)) if r6b else ("round 7 base", (pre6, pre7, ft))
    ploss = pre_loss(os.path.join(r6_base, "pretrain"), 4000) if r6b else pre_loss(os.path.join(r7, "pretrain"), steps7)
    for suffix, extra in (("held", ""), ("te0.1_held", ", `--temporal-ensemble 0.1`")):
        h = load(os.path.join(r7, f"eval_{v}_{suffix}.jsonl"))
        if h is None:
            continue
        own = load(os.path.join(r7, f"eval_{v}_own.jsonl")) if suffix == "held" else None
        rows.append((f"**{base_label} + {label}**{extra} (`r7/ft_{v}`)", cell(own), "-", cell(h), no_lift(h),
                     near_misses(h), ploss, flow_tail(os.path.join(r7, f"ft_{v}")), minutes(*secs)))
        summary[f"{v}_{suffix}"] = k_of(h)
        if suffix == "held":
            summary[f"{v}_own"] = k_of(own)
            summary[f"{v}_cpu_s"] = None if None in secs else sum(secs)
            fm = flow_means(os.path.join(r7, f"ft_{v}"))
            summary[f"{v}_ft_flow"] = None if fm is None else [round(x, 4) for x in fm]
print("| policy | own fine-tuning layouts 5000-5019 | held-out 100-119 | held-out 100-149 | failures: no lift / lift + misplace | of which misplaced within 3-4 cm | pretraining flow loss (last 100 steps) | fine-tune flow loss (first 50 / last 100 steps) | CPU-minutes (r6 pretrain + continuation + fine-tune) |")
print("|---|---|---|---|---|---|---|---|---|")
for r in rows:
    print("| " + " | ".join(r) + " |")
if os.path.isdir(r7):
    json.dump(summary, open(os.path.join(r7, "summary.json"), "w"), indent=1)
