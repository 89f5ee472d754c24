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
