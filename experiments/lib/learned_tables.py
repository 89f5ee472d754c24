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
