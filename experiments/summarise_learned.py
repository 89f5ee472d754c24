#!/usr/bin/env python3
"""Summarise runs/learned: success tables (each learned variant beside the expert and the
open-loop replay), mean diagnostics, CPU budget, and a learning-curve PNG (flow loss vs step,
closed-loop success vs fine-tuning step).

Usage: experiments/summarise_learned.py [RUN] [ADAPTER]   (default runs/learned lora)

Variants (env VARIANTS, JSON {"SUBDIR|TAG": label}): SUBDIR is a pipeline folder under RUN (""
for RUN itself, which holds round 1), TAG a suffix of its file names. A variant's files are
SUBDIR/eval_<adapter>_<task><TAG>.jsonl (final checkpoint of SUBDIR/ft_<adapter>_<task><TAG>),
SUBDIR/eval_<adapter>_<task><TAG>_s<N>.jsonl (step-N checkpoint), and for round 1
eval_250_<adapter>_<task>.jsonl (step 250). The expert and replay rates are SUBDIR's own files
when it has them, else RUN's. Writes RUN/summary.json, RUN/tables.md, RUN/learning_curve.png."""
import json, os, sys

run = sys.argv[1] if len(sys.argv) > 1 else "runs/learned"
adapter = sys.argv[2] if len(sys.argv) > 2 else "lora"
tasks = ["spatial", "piper"]
VARIANTS = json.loads(os.environ.get("VARIANTS", "null")) or {
    "|": "round 1: clean demos, pretrain 1000 steps",
    "clean|": "round 2: clean demos, pretrain 1500 steps",
    "dart|": "round 2: DART demos (std 0.15, corr 0.8), pretrain 1500 steps",
    "clean|_long": "round 2: clean demos, pretrain 1500 steps, 1500-step fine-tune",
    "r3|": "round 3: pretrain 4000 steps, +120 Piper / +40 Spatial demos, 1500-step fine-tune",
    "r3|_600": "round 3 base, 600-step fine-tune",
    "r3_olddata|": "round 3 attribution: pretrain 4000 steps on round 2's set, 1500-step fine-tune",
}
# Pipelines without their own expert / replay files take them from this one (else RUN's).
FALLBACK = {"r3_olddata": "r3"}

# Evaluation-time ablations of a final checkpoint: (task -> (SUBDIR, file), label, fine-tune steps).
EVAL_ABLATIONS = [
    (lambda t: ("", f"eval_noise0_{adapter}_{t}.jsonl"), "round 1 + `rollout --noise-scale 0` (INVALID: the switch had no effect before 2026-12-22; episode for episode the noise-scale-1 run)", 600),
    (lambda t: ("clean", f"eval_te0.1_{adapter}_{t}.jsonl"), "round 2 clean + `rollout --temporal-ensemble 0.1`", 600),
    (lambda t: ("dart", f"eval_te0.1_{adapter}_{t}.jsonl"), "round 2 DART + `rollout --temporal-ensemble 0.1`", 600),
    (lambda t: ("clean", f"eval_te0.1_{adapter}_{t}_long.jsonl"), "round 2 clean, fine-tune 1500 steps, + `--temporal-ensemble 0.1`", 1500),
    (lambda t: ("r3", f"eval_te0.1_{adapter}_{t}.jsonl"), "round 3, fine-tune 1500 steps, + `--temporal-ensemble 0.1`", 1500),
]

def load(path):
    if not os.path.exists(path):
        return None
    return [json.loads(l) for l in open(path) if l.startswith("{")]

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

def path(sub, name):
    return os.path.join(run, sub, name) if sub else os.path.join(run, name)

def ft_steps(sub, t, tag):
    p = path(sub, f"ft_{adapter}_{t}{tag}/checkpoint/train_state.json")
    if os.path.exists(p):
        return json.load(open(p))["step"]
    # Checkpoint not committed: a finished run (DONE) ends at its last logged step.
    m = load(path(sub, f"ft_{adapter}_{t}{tag}/metrics.jsonl"))
    done = os.path.exists(path(sub, f"ft_{adapter}_{t}{tag}/DONE"))
    return max(r["step"] for r in m) if m and done else None

def curve_of(sub, t, tag):
    pts = []
    if sub == "" and tag == "":
        r = rate(load(path(sub, f"eval_250_{adapter}_{t}.jsonl")))
        if r:
            pts.append((250, r))
    d = path(sub, "")
    pre = f"eval_{adapter}_{t}{tag}_s"
    for f in sorted(os.listdir(d)) if os.path.isdir(d) else []:
        if f.startswith(pre) and f.endswith(".jsonl") and f[len(pre):-6].isdigit():
            pts.append((int(f[len(pre):-6]), rate(load(os.path.join(d, f)))))
    r = rate(load(path(sub, f"eval_{adapter}_{t}{tag}.jsonl")))
    if r and ft_steps(sub, t, tag) is not None:
        pts.append((ft_steps(sub, t, tag), r))
    return sorted(set((x, a, b) for x, (a, b) in pts))

def first(*paths):
    for p in paths:
        rows = load(p)
        if rows is not None:
            return rows
    return None

summary = {"tasks": {}}
for t in tasks:
    variants = {}
    for key, label in VARIANTS.items():
        sub, tag = key.split("|")
        pol = load(path(sub, f"eval_{adapter}_{t}{tag}.jsonl"))
        c = curve_of(sub, t, tag)
        if pol is None and not c:
            continue
        fb = FALLBACK.get(sub, "")
        exp = first(path(sub, f"expert_{t}.jsonl"), path(fb, f"expert_{t}.jsonl"), path("", f"expert_{t}.jsonl"))
        reps = {s: rate(first(path(sub, f"replay_{t}_{s}.jsonl"), path(fb, f"replay_{t}_{s}.jsonl"),
                              path("", f"replay_{t}_{s}.jsonl")))
                for s in (5000, 5001, 5002)}
        variants[key] = {"label": label, "policy": rate(pol), "steps": ft_steps(sub, t, tag),
                         "policy_diagnostics": mean_diag(pol), "expert": rate(exp),
                         "expert_diagnostics": mean_diag(exp), "replay": reps,
                         "curve": [(x, a / b, b) for x, a, b in c]}
    summary["tasks"][t] = {"variants": variants}

cpu = {}
subs = sorted({k.split("|")[0] for k in VARIANTS})
for sub in subs:
    for f in ("cpu_part1.tsv", "cpu.tsv"):
        p = path(sub, f)
        if os.path.exists(p):
            for l in open(p):
                q = l.rstrip("\n").split("\t")
                if len(q) >= 2 and q[1]:
                    k = f"{sub or 'round1'}/{q[0]}"
                    row = cpu.setdefault(k, {"cpu_s": 0.0, "wall_s": None, "load": None})
                    row["cpu_s"] += float(q[1])
                    if len(q) >= 3 and q[2].strip().isdigit():
                        row["wall_s"] = (row["wall_s"] or 0) + int(q[2])
                    if len(q) >= 4:
                        row["load"] = q[3]
summary["cpu_seconds"] = cpu
json.dump(summary, open(f"{run}/summary.json", "w"), indent=1)

def losses(p):
    by = {}
    for r in load(p) or []:
        by[r["step"]] = r["flow"]  # last write per step wins (a resumed run repeats steps)
    xs = sorted(by)
    out, w = [], 25
    for i, x in enumerate(xs):
        seg = [by[xs[j]] for j in range(max(0, i - w + 1), i + 1)]
        out.append((x, sum(seg) / len(seg)))
    return out

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

colours = {"spatial": "tab:blue", "piper": "tab:red"}
styles = ["-", "--", "-.", ":"]
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(16, 5.5))
for k, sub in enumerate(subs):
    pre = losses(path(sub, "pretrain/metrics.jsonl"))
    if pre:
        ax1.plot(*zip(*pre), color="0.3", ls=styles[k % 4], label=f"pretrain ({sub or 'round 1'})")
xmax = 600
for t in tasks:
    for k, (key, v) in enumerate(summary["tasks"][t]["variants"].items()):
        sub, tag = key.split("|")
        npre = max([x for x, _ in losses(path(sub, "pretrain/metrics.jsonl"))] or [0])
        ft = losses(path(sub, f"ft_{adapter}_{t}{tag}/metrics.jsonl"))
        if ft:
            ax1.plot([npre + x for x, _ in ft], [y for _, y in ft], color=colours[t],
                     ls=styles[k % 4], label=f"{t}: {v['label']}")
        c = v["curve"]
        if c:
            xmax = max(xmax, max(x for x, _, _ in c))
            ax2.plot([x for x, _, _ in c], [y for _, y, _ in c], "osD"[k % 3], ls=styles[k % 4],
                     color=colours[t], label=f"{t}: {v['label']}")
    vs = list(summary["tasks"][t]["variants"].values())
    if vs:
        r = [x for x in vs[-1]["replay"].values() if x]
        if r:
            ax2.axhline(sum(a for a, _ in r) / sum(b for _, b in r), color=colours[t],
                        ls=(0, (1, 3)), lw=1, label=f"{t}: open-loop replay (mean of 3 demos)")
for t in tasks:
    for k, (f, label, steps) in enumerate(EVAL_ABLATIONS[1:]):
        r = rate(load(path(*f(t))))
        if r:
            ax2.plot([steps], [r[0] / r[1]], marker="*^vP"[k % 4], ms=11, ls="none", color=colours[t],
                     label=f"{t}: {label}")
ax1.set_yscale("log")
ax1.set_xlabel("optimizer step (each fine-tune drawn after its pretraining)")
ax1.set_ylabel("flow loss, mean over the 7 action dims (25-step mean)")
ax1.legend(fontsize=6, loc="upper right")
ax2.axhline(1.0, color="0.5", ls=":", label="scripted expert (both tasks)")
ax2.set_ylim(-0.02, 1.05)
ax2.set_xlim(-30, xmax + 30)
ax2.set_xlabel("LoRA fine-tuning step")
ax2.set_ylabel("closed-loop success, 50 held-out seeds (100-149)")
ax2.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
fig.tight_layout()
fig.savefig(f"{run}/learning_curve.png", dpi=90, bbox_inches="tight")

def fmt(r):
    return "-" if not r else f"{r[0]}/{r[1]} ({100 * r[0] / r[1]:.0f} %)"

names = {"spatial": "Spatial-style (`libero_spatial_0`)", "piper": "Piper (`piper_red_cube`)"}
lines = ["| task | learned policy (LoRA) | fine-tune steps | success | open-loop replay of seed 5000 / 5001 / 5002 | scripted expert |",
         "|---|---|---|---|---|---|"]
for t in tasks:
    for key, v in summary["tasks"][t]["variants"].items():
        rep = " / ".join(fmt(v["replay"][s]) for s in (5000, 5001, 5002))
        for x, y, n in v["curve"]:
            lines.append(f"| {names[t]} | {v['label']} | {x} | {fmt((round(y * n), n))} | {rep} | {fmt(v['expert'])} |")
    # Evaluation-time ablations of a variant's final checkpoint: (file, label).
    for f, label, steps in EVAL_ABLATIONS:
        extra = rate(load(path(*f(t))))
        if extra:
            lines.append(f"| {names[t]} | {label} | {steps} | {fmt(extra)} | as above | as above |")
lines += ["", "| task: who | episodes | mean max lift (m) | never closed | mean gripper flips | mean blocked-descent steps | mean hover share | mean max orientation drift (rad) | mean final object-target xy (m) |",
          "|---|---|---|---|---|---|---|---|---|"]
def drow(label, rows):
    if not rows:
        return
    d = mean_diag(rows)
    lines.append(f"| {label} | {len(rows)} | {d['max_lift']} | {d['never_closed']} | {d['gripper_flips']} | {d['blocked_descent_steps']} | {d['hover_share']} | {d['max_orientation_drift']} | {d['final_object_target_xy']} |")
for t in tasks:
    drow(f"{t}: expert", load(path("", f"expert_{t}.jsonl")))
    drow(f"{t}: expert (round 3 code)", load(path("r3", f"expert_{t}.jsonl")))
    for key, v in summary["tasks"][t]["variants"].items():
        sub, tag = key.split("|")
        pol = load(path(sub, f"eval_{adapter}_{t}{tag}.jsonl")) or []
        drow(f"{t}: {v['label']}, successes", [r for r in pol if r["success"]])
        drow(f"{t}: {v['label']}, failures", [r for r in pol if not r["success"]])
for t in tasks:
    for f, label, _ in EVAL_ABLATIONS[1:]:
        rows = load(path(*f(t))) or []
        drow(f"{t}: {label}, successes", [r for r in rows if r["success"]])
        drow(f"{t}: {label}, failures", [r for r in rows if not r["success"]])
drow("old PhaseLoRA checkpoint (runs/spatial_phaselora), seeds 5000-5005", load(path("", "diagnose_old/old_phaselora_seeds5000.jsonl")))
lines += ["", "| stage | CPU seconds (user + sys) | wall seconds | load average at the end (1/5/15 min) |", "|---|---|---|---|"]
for k, v in cpu.items():
    lines.append(f"| {k} | {v['cpu_s']:.1f} | {v['wall_s'] if v['wall_s'] is not None else '-'} | {v['load'] or '-'} |")
open(f"{run}/tables.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
