"""Shared helpers of the issue-11 table scripts (experiments/summarise_round*.py): rollout JSONL
loading, 95 % Wilson intervals and the `k/n (p %, lo-hi)` success cell."""
import json, math, os


def load(path):
    if not os.path.exists(path):
        return None
    return [json.loads(l) for l in open(path) if l.startswith("{")]


def wilson(k, n, z=1.96):
    if n == 0:
        return (0.0, 0.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def cell(rows):
    if rows is None:
        return "-"
    k, n = sum(r["success"] for r in rows), len(rows)
    lo, hi = wilson(k, n)
    return f"{k}/{n} ({100 * k / n:.0f} %, {100 * lo:.0f}-{100 * hi:.0f})"


def no_lift(rows):
    """`no lift / lift + misplace` counts of the failed episodes (no lift: max lift < 3 cm)."""
    if not rows:
        return "-"
    fails = [r for r in rows if not r["success"]]
    nl = sum(1 for r in fails if r.get("diagnostics", {}).get("max_lift", 0.0) < 0.03)
    return f"{nl} / {len(fails) - nl}"


def yaw(rows):
    """Mean |yaw action| over the episodes."""
    if not rows:
        return "-"
    v = [r["diagnostics"]["mean_abs_rot_action"][2] for r in rows if r.get("diagnostics")]
    return f"{sum(v) / len(v):.3f}"


def cpu(d, name):
    """CPU seconds of stage `name` in d/cpu.tsv (summed: a resumed stage has one row per run)."""
    p = os.path.join(d, "cpu.tsv")
    if not os.path.exists(p):
        return None
    v = None
    for line in open(p):
        f = line.rstrip("\n").split("\t")
        if f[0] == name:
            v = (v or 0.0) + float(f[1])
    return v


def flow_means(d, head=50, tail=100):
    """Mean flow loss of the first `head` and the last `tail` steps of d/metrics.jsonl."""
    p = os.path.join(d, "metrics.jsonl")
    if not os.path.exists(p):
        return None
    last = {}
    for l in open(p):
        m = json.loads(l)
        last[m["step"]] = m["flow"]
    steps = sorted(last)
    first = [last[s] for s in steps[:head]]
    end = [last[s] for s in steps[-tail:]]
    return sum(first) / len(first), sum(end) / len(end)


def flow_tail(d):
    """`first 50 / last 100 steps` mean flow loss of a run folder, as a table cell."""
    m = flow_means(d)
    return "-" if m is None else f"{m[0]:.3f} / {m[1]:.3f}"


def minutes(*secs):
    """CPU seconds as `a + b = total` CPU minutes."""
    if any(s is None for s in secs):
        return "-"
    return " + ".join(f"{s / 60:.1f}" for s in secs) + (f" = {sum(secs) / 60:.1f}" if len(secs) > 1 else "")


def near_misses(rows):
    """Failed episodes that lifted the object 3 cm or more and ended 3-4 cm from the target centre."""
    if not rows:
        return "-"
    return str(sum(1 for r in rows if not r["success"]
                   and r["diagnostics"]["max_lift"] >= 0.03
                   and r["diagnostics"]["final_object_target_xy"] < 0.04))


def k_of(rows):
    """`[successes, episodes]` of a loaded JSONL (None when absent)."""
    return None if rows is None else [sum(r["success"] for r in rows), len(rows)]


def variant_rows(d, name, path, label):
    """Table rows of one pipeline folder d (shown as `name`, its files under `path` (pretrain/ + ft_lora/ + eval_*.jsonl + cpu.tsv): the base
    alone and the base + LoRA, as (policy, image path / label, base held-out 100-119, own
    5000-5019, held-out 100-149, failures, near misses, flow loss, CPU-minutes), and its summary entry."""
    if not os.path.exists(os.path.join(d, "pretrain", "DONE")):
        return [], None
    pre = cpu(d, "pretrain")
    base = load(os.path.join(d, "eval_base_piper.jsonl"))
    rows = [(f"{name} base alone (`{path}/eval_base_piper.jsonl`)", label, cell(base), "-", "-", no_lift(base),
             near_misses(base), flow_tail(os.path.join(d, "pretrain")), minutes(pre))]
    entry = {"pretrain_cpu_s": pre, "base": k_of(base)}
    if os.path.exists(os.path.join(d, "ft_lora", "DONE")):
        ft = cpu(d, "ft_lora")
        h = load(os.path.join(d, "eval_lora_held.jsonl"))
        own = load(os.path.join(d, "eval_lora_own.jsonl"))
        rows.append((f"**{name} base + LoRA** (`{path}/eval_lora_held.jsonl`)", label, "-", cell(own), cell(h),
                     no_lift(h), near_misses(h), flow_tail(os.path.join(d, "ft_lora")), minutes(pre, ft)))
        fm = flow_means(os.path.join(d, "ft_lora"))
        entry.update({"lora_held": k_of(h), "lora_own": k_of(own), "ft_cpu_s": ft,
                      "cpu_s": None if None in (pre, ft) else pre + ft,
                      "ft_flow": None if fm is None else [round(x, 4) for x in fm]})
    return rows, entry


def floor_rows(r6):
    """The scripted expert's and the three open-loop replays' rows (round 6's files) in the
    9-column layout of the round 8 and 10 tables (success in the held-out 100-149 column)."""
    ex = load(os.path.join(r6, "expert_piper.jsonl"))
    rows = [("scripted expert (`r6/expert_piper.jsonl`)", "-", "-", "-", cell(ex), no_lift(ex), near_misses(ex), "-", "-")]
    for s in (5000, 5001, 5002):
        rp = load(os.path.join(r6, f"replay_piper_{s}.jsonl"))
        rows.append((f"open-loop replay of demo {s} (`r6/replay_piper_{s}.jsonl`)", "-", "-", "-", cell(rp), no_lift(rp),
                     near_misses(rp), "-", "-"))
    return rows


def print_table(columns, rows):
    """Prints a markdown table: a header of `columns`, then one line per row tuple."""
    print("| " + " | ".join(columns) + " |")
    print("|" + "---|" * len(columns))
    for r in rows:
        print("| " + " | ".join(r) + " |")
