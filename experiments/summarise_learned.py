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

summary = {"tasks": {}}
for t in tasks:
    pol = load(f"{run}/eval_{adapter}_{t}.jsonl")
    exp = load(f"{run}/expert_{t}.jsonl")
    reps = {s: rate(load(f"{run}/replay_{t}_{s}.jsonl")) for s in (5000, 5001, 5002)}
    curve = []
    for name, step in [("eval_base", 0), ("eval_250", 250), ("eval", None)]:
        p = f"{run}/{name}_{adapter}_{t}.jsonl" if name != "eval" else f"{run}/eval_{adapter}_{t}.jsonl"
        if name == "eval_base":
            p = f"{run}/eval_base_{t}.jsonl"
        r = rate(load(p))
        if r:
            if step is None:
                m = load(f"{run}/ft_{adapter}_{t}/metrics.jsonl") or [{"step": 0}]
                step = max(x["step"] for x in m)
            curve.append((step, r[0] / r[1], r[1]))
    summary["tasks"][t] = {
        "policy": rate(pol), "expert": rate(exp), "replay": reps,
        "policy_diagnostics": mean_diag(pol), "expert_diagnostics": mean_diag(exp),
        "curve": curve,
    }
cpu = {}
for f in ("cpu_part1.tsv", "cpu.tsv"):
    if os.path.exists(f"{run}/{f}"):
        for l in open(f"{run}/{f}"):
            p = l.rstrip("\n").split("\t")
            if len(p) >= 2 and p[1]:
                cpu[p[0]] = float(p[1])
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
fts = {t: losses(f"{run}/ft_{adapter}_{t}/metrics.jsonl") for t in tasks}
npre = max([x for x, _ in pre] or [0])
colours = {"spatial": "tab:blue", "piper": "tab:red"}
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
if pre:
    ax1.plot(*zip(*pre), color="0.3", label="pretrain (2 tasks)")
for t in tasks:
    if fts[t]:
        ax1.plot([npre + x for x, _ in fts[t]], [y for _, y in fts[t]], color=colours[t],
                 label=f"fine-tune {adapter}: {t}")
ax1.set_yscale("log")
ax1.set_xlabel("optimizer step (fine-tuning starts after pretraining)")
ax1.set_ylabel("flow loss (25-step mean)")
ax1.legend()
for t in tasks:
    c = summary["tasks"][t]["curve"]
    if c:
        ax2.plot([x for x, _, _ in c], [y for _, y, _ in c], "o-", color=colours[t],
                 label=f"{t}: learned ({c[-1][2]} episodes per point)")
    r = [v for v in summary["tasks"][t]["replay"].values() if v]
    if r:
        ax2.axhline(sum(a for a, _ in r) / sum(b for _, b in r), color=colours[t], ls="--",
                    label=f"{t}: open-loop replay (mean of 3 demos)")
ax2.axhline(1.0, color="0.5", ls=":", label="scripted expert (both tasks)")
ax2.set_ylim(-0.02, 1.05)
ax2.set_xlim(-30, max([x for t in tasks for x, _, _ in summary["tasks"][t]["curve"]] + [600]) + 30)
ax2.set_xlabel("fine-tuning step")
ax2.set_ylabel("closed-loop success (seeds 100-149)")
ax2.legend(fontsize=8, loc="lower right")
fig.tight_layout()
fig.savefig(f"{run}/learning_curve.png", dpi=90)

# Markdown tables (printed to <run>/tables.md).
def fmt(r):
    return "-" if not r else f"{r[0]}/{r[1]} ({100 * r[0] / r[1]:.0f} %)"

lines = ["| task | learned: LoRA fine-tune (final) | same, noise scale 0 | after 250 fine-tune steps | pretrained base, no fine-tune | open-loop replay of seed 5000 / 5001 / 5002 | scripted expert |",
         "|---|---|---|---|---|---|---|"]
names = {"spatial": "Spatial-style (`libero_spatial_0`)", "piper": "Piper (`piper_red_cube`)"}
for t in tasks:
    T = summary["tasks"][t]
    rep = " / ".join(fmt(T["replay"][s]) for s in (5000, 5001, 5002))
    lines.append(f"| {names[t]} | {fmt(T['policy'])} | {fmt(rate(load(f'{run}/eval_noise0_{adapter}_{t}.jsonl')))} | "
                 f"{fmt(rate(load(f'{run}/eval_250_{adapter}_{t}.jsonl')))} | {fmt(rate(load(f'{run}/eval_base_{t}.jsonl')))} | {rep} | {fmt(T['expert'])} |")
lines += ["", "| task | episodes | mean max lift (m) | never closed | mean gripper flips | mean blocked-descent steps | mean hover share | mean max orientation drift (rad) | mean final object-target xy (m) |",
          "|---|---|---|---|---|---|---|---|---|"]
def drow(label, rows):
    if not rows:
        return
    d = mean_diag(rows)
    lines.append(f"| {label} | {len(rows)} | {d['max_lift']} | {d['never_closed']} | {d['gripper_flips']} | {d['blocked_descent_steps']} | {d['hover_share']} | {d['max_orientation_drift']} | {d['final_object_target_xy']} |")
for t in tasks:
    pol = load(f"{run}/eval_{adapter}_{t}.jsonl") or []
    drow(f"{t}: expert", load(f"{run}/expert_{t}.jsonl"))
    drow(f"{t}: learned, successes", [r for r in pol if r["success"]])
    drow(f"{t}: learned, failures", [r for r in pol if not r["success"]])
drow("old PhaseLoRA checkpoint (runs/spatial_phaselora), seeds 5000-5005", load(f"{run}/diagnose_old/old_phaselora_seeds5000.jsonl"))
lines += ["", "| stage | CPU seconds |", "|---|---|"]
for k, v in cpu.items():
    lines.append(f"| {k} | {v:.1f} |")
open(f"{run}/tables.md", "w").write("\n".join(lines) + "\n")
