#!/usr/bin/env python3
"""q01/q99 of the 7-D actions of episode datasets (format v1), to show how far a fine-tuning
set's statistics are from the pretraining set's: what `train finetune --norm-stats data` would
change for the frozen base. Usage: compare_norm_stats.py DATASET... (prints JSON)."""
import json, os, struct, sys

def quantile(v, q):
    v = sorted(v)
    pos = q * (len(v) - 1)
    lo = int(pos)
    hi = min(lo + 1, len(v) - 1)
    w = pos - lo
    return v[lo] * (1 - w) + v[hi] * w

out = {}
for root in sys.argv[1:]:
    cols = [[] for _ in range(7)]
    for ep in sorted(os.listdir(root)):
        if not ep.startswith("ep_"):
            continue
        h = json.load(open(os.path.join(root, ep, "episode.json")))
        sd = h["state_dim"]
        img = sum(c["width"] * c["height"] * 3 for c in h["cameras"])
        rec = (sd + 8) * 4 + img
        data = open(os.path.join(root, ep, "steps.bin"), "rb").read()
        for t in range(h["num_steps"]):
            a = struct.unpack_from("<7f", data, t * rec + sd * 4)
            for c, x in zip(cols, a):
                c.append(x)
    out[root] = {"steps": len(cols[0]),
                 "q01": [round(quantile(c, 0.01), 4) for c in cols],
                 "q99": [round(quantile(c, 0.99), 4) for c in cols]}
print(json.dumps(out, indent=1))
