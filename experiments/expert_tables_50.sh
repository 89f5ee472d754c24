#!/bin/bash
# The expert's evaluation tables over all 50 fixed initial states of every task of the four
# LIBERO evaluation suites (issue 10's protocol), each into a fresh folder under $OUT
# (default runs/eval/full50_$DAY). A rerun with the same OUT skips finished episodes.
#   DAY=2026-12-25 experiments/expert_tables_50.sh
set -euo pipefail
cd "$(dirname "$0")/.."
DAY=${DAY:-$(date -u +%F)}
OUT=${OUT:-runs/eval/full50_$DAY}
ENVS=${ENVS:-2}
cargo build --release --bin eval
mkdir -p "$OUT"
git rev-parse HEAD > "$OUT/commit.txt"
for suite in ${SUITES:-libero_spatial libero_object libero_goal libero_10}; do
    target/release/eval --suite "$suite" --trials-per-task 50 --envs "$ENVS" --out "$OUT/expert_$suite"
done
python3 - "$OUT" <<'PY'
import json, sys, pathlib
out = pathlib.Path(sys.argv[1])
lines = ["| suite | episodes | successes | rate | tasks >= 95 % | tasks below (task: successes of 50) |",
         "|---|---:|---:|---:|---:|---|"]
for d in sorted(out.glob("expert_*")):
    rows = [json.loads(l) for l in open(d / "episodes.jsonl")]
    per = {}
    for r in rows:
        per.setdefault(r["task"], []).append(r["success"])
    ok = sum(sum(v) for v in per.values())
    good = [t for t, v in per.items() if sum(v) >= 0.95 * len(v)]
    below = ", ".join(f"{t}: {sum(v)}" for t, v in sorted(per.items()) if t not in good)
    lines.append(f"| {d.name[7:]} | {len(rows)} | {ok} | {100*ok/len(rows):.1f} % | {len(good)} of {len(per)} | {below} |")
(out / "SUMMARY.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
PY
