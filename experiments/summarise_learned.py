#!/usr/bin/env python3
"""Summarise a runs/learned-style folder: success tables (policy, expert, open-loop replay),
mean diagnostics, CPU budget, and a learning-curve PNG (flow loss vs step, success vs
fine-tuning step). Usage: experiments/summarise_learned.py runs/learned [ADAPTER]
Writes <run>/summary.json and <run>/learning_curve.png (matplotlib)."""
import json, os, subprocess, sys, math

run = sys.argv[1] if len(sys.argv) > 1 else "runs/learned"
adapter = sys.argv[2] if len(sys.argv) > 2 else "lora"
tasks = ["spatial", "piper"]

def load(path):
    if not os.path.exists(path):
        return None
    rows = [json.loads(l) for l in open(path) if l.startswith("{")]
    return rows

def rate(rows):
    return None if rows is None else (sum(r["success"] for r in rows), len(rows))

def mean_diag(rows):
    if not rows:
        return {}
    keys = ["max_lift", "closest_approach", "final_object_target_xy", "hover_share",
            "blocked_descent_steps", "gripper_flips", "max_orientation_drift"]
    out = {}
    for k in keys:
        v = [r["diagnostics"][k] for r in rows if r.get("diagnostics", {}).get(k) is not None]
        out[k] = round(sum(v) / len(v), 4) if v else None
    closes = [r["diagnostics"]["first_close_step"] for r in rows if r.get("diagnostics")]
    out["never_closed"] = sum(c is None for c in closes)
    return out

# Variants of the learned policy: tag -> label. Files: eval_<adapter>_<task><tag>.jsonl (final
# checkpoint of ft_<adapter>_<task><tag>), eval_<adapter>_<task><tag>_s<N>.jsonl (the step-N
# checkpoint), and round 1's eval_250_<adapter>_<task>.jsonl (step 250 of the clean run).
VARIANTS = json.loads(os.environ.get("VARIANTS", "null")) or {
    "": "clean demos",
    "_dart": "DART demos (noise 0.2/0.2, corr 0.8)",
}

def ft_steps(t, tag):
    path = f"{run}/ft_{adapter}_{t}{tag}/checkpoint/train_state.json"
    return json.load(open(path))["step"] if os.path.exists(path) else None

def curve_of(t, tag):
    pts = []
    if tag == "":
        r = rate(load(f"{run}/eval_250_{adapter}_{t}.jsonl"))
        if r:
            pts.append((250, r))
    d = f"{run}"
    for f in sorted(os.listdir(d)):
        pre = f"eval_{adapter}_{t}{tag}_s"
        if f.startswith(pre) and f.endswith(".jsonl") and f[len(pre):-6].isdigit():
            pts.append((int(f[len(pre):-6]), rate(load(f"{d}/{f}"))))
    r = rate(load(f"{run}/eval_{adapter}_{t}{tag}.jsonl"))
    if r and ft_steps(t, tag) is not None:
        pts.append((ft_steps(t, tag), r))
    return sorted(set((x, a, b) for x, (a, b) in pts))

summary = {"tasks": {}}
for t in tasks:
    exp = load(f"{run}/expert_{t}.jsonl")
    reps = {s: rate(load(f"{run}/replay_{t}_{s}.jsonl")) for s in (5000, 5001, 5002)}
    variants = {}
    for tag, label in VARIANTS.items():
        pol = load(f"{run}/eval_{adapter}_{t}{tag}.jsonl")
        if pol is None and not curve_of(t, tag):
            continue
        variants[tag] = {"label": label, "policy": rate(pol), "steps": ft_steps(t, tag),
                         "policy_diagnostics": mean_diag(pol),
                         "curve": [(x, a / b, b) for x, a, b in curve_of(t, tag)]}
    summary["tasks"][t] = {"variants": variants, "expert": rate(exp), "replay": reps,
                           "expert_diagnostics": mean_diag(exp)}
cpu = {}
for f in ("cpu_part1.tsv", "cpu.tsv"):
    if os.path.exists(f"{run}/{f}"):
        for l in open(f"{run}/{f}"):
            p = l.rstrip("\n").split("\t")
            if len(p) >= 2 and p[1]:
                cpu[p[0]] = cpu.get(p[0], 0.0) + float(p[1])
summary["cpu_seconds"] = cpu
json.dump(summary, open(f"{run}/summary.json", "w"), indent=1)
print(json.dumps(summary, indent=1))

# Learning curve: two panels, drawn as SVG.
def losses(path):
    rows = load(path) or []
    by = {}
    for r in rows:
        by[r["step"]] = r["flow"]  # last write per step wins (a resumed run repeats steps)
    xs = sorted(by)
    # moving average over 25 steps
    out, w = [], 25
    for i, x in enumerate(xs):
        seg = [by[xs[j]] for j in range(max(0, i - w + 1), i + 1)]
        out.append((x, sum(seg) / len(seg)))
    return out

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

pre = losses(f"{run}/pretrain/metrics.jsonl")
npre = max([x for x, _ in pre] or [0])
colours = {"spatial": "tab:blue", "piper": "tab:red"}
styles = ["-", "--", "-.", ":"]
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
if pre:
    ax1.plot(*zip(*pre), color="0.3", label="pretrain (2 tasks)")
xmax = 600
for t in tasks:
    for k, (tag, v) in enumerate(summary["tasks"][t]["variants"].items()):
        ft = losses(f"{run}/ft_{adapter}_{t}{tag}/metrics.jsonl")
        if ft:
            ax1.plot([npre + x for x, _ in ft], [y for _, y in ft], color=colours[t],
                     ls=styles[k % 4], label=f"fine-tune {t}: {v['label']}")
        c = v["curve"]
        if c:
            xmax = max(xmax, max(x for x, _, _ in c))
            ax2.plot([x for x, _, _ in c], [y for _, y, _ in c], "o", ls=styles[k % 4],
                     color=colours[t], label=f"{t}: {v['label']}")
    r = [v for v in summary["tasks"][t]["replay"].values() if v]
    if r:
        ax2.axhline(sum(a for a, _ in r) / sum(b for _, b in r), color=colours[t], ls=(0, (1, 3)),
                    lw=1, label=f"{t}: open-loop replay (mean of 3 demos)")
ax1.set_yscale("log")
ax1.set_xlabel("optimizer step (fine-tuning starts after pretraining)")
ax1.set_ylabel("flow loss (25-step mean)")
ax1.legend(fontsize=7)
ax2.axhline(1.0, color="0.5", ls=":", label="scripted expert (both tasks)")
ax2.set_ylim(-0.02, 1.05)
ax2.set_xlim(-30, xmax + 30)
ax2.set_xlabel("fine-tuning step (LoRA)")
ax2.set_ylabel("closed-loop success, 50 held-out seeds (100-149)")
ax2.legend(fontsize=7, loc="lower right")
fig.tight_layout()
fig.savefig(f"{run}/learning_curve.png", dpi=90)

# Markdown tables (printed to <run>/tables.md).
def fmt(r):
    return "-" if not r else f"{r[0]}/{r[1]} ({100 * r[0] / r[1]:.0f} %)"

lines = ["| task | learned policy (LoRA fine-tune) | fine-tune steps | success | open-loop replay of seed 5000 / 5001 / 5002 | scripted expert |",
         "|---|---|---|---|---|---|"]
names = {"spatial": "Spatial-style (`libero_spatial_0`)", "piper": "Piper (`piper_red_cube`)"}
for t in tasks:
    T = summary["tasks"][t]
    rep = " / ".join(fmt(T["replay"][s]) for s in (5000, 5001, 5002))
    for tag, v in T["variants"].items():
        for x, y, n in v["curve"]:
            lines.append(f"| {names[t]} | {v['label']} | {x} | {fmt((round(y * n), n))} | {rep} | {fmt(T['expert'])} |")
    extra = rate(load(f"{run}/eval_noise0_{adapter}_{t}.jsonl"))
    if extra:
        lines.append(f"| {names[t]} | clean demos, `rollout --noise-scale 0` | 600 | {fmt(extra)} | {rep} | {fmt(T['expert'])} |")
lines += ["", "| task | episodes | mean max lift (m) | never closed | mean gripper flips | mean blocked-descent steps | mean hover share | mean max orientation drift (rad) | mean final object-target xy (m) |",
          "|---|---|---|---|---|---|---|---|---|"]
def drow(label, rows):
    if not rows:
        return
    d = mean_diag(rows)
    lines.append(f"| {label} | {len(rows)} | {d['max_lift']} | {d['never_closed']} | {d['gripper_flips']} | {d['blocked_descent_steps']} | {d['hover_share']} | {d['max_orientation_drift']} | {d['final_object_target_xy']} |")
for t in tasks:
    drow(f"{t}: expert", load(f"{run}/expert_{t}.jsonl"))
    for tag, v in summary["tasks"][t]["variants"].items():
        pol = load(f"{run}/eval_{adapter}_{t}{tag}.jsonl") or []
        drow(f"{t}: {v['label']}, successes", [r for r in pol if r["success"]])
        drow(f"{t}: {v['label']}, failures", [r for r in pol if not r["success"]])
drow("old PhaseLoRA checkpoint (runs/spatial_phaselora), seeds 5000-5005", load(f"{run}/diagnose_old/old_phaselora_seeds5000.jsonl"))
lines += ["", "| stage | CPU seconds |", "|---|---|"]
for k, v in cpu.items():
    lines.append(f"| {k} | {v:.1f} |")
open(f"{run}/tables.md", "w").write("\n".join(lines) + "\n")
