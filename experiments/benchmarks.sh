#!/usr/bin/env bash
# All benchmarks of the workbench, run one after another on a quiet machine. Each benchmark's
# last stdout line is one JSON object; they are collected into runs/benchmarks/*.json.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins
mkdir -p runs/benchmarks
run() { local name=$1; shift; "$@" > "runs/benchmarks/$name.log" 2>&1; tail -n 1 "runs/benchmarks/$name.log" > "runs/benchmarks/$name.json"; echo "$name: $(cat runs/benchmarks/$name.json)"; }
run sim target/release/bench_sim --runs 5
run render target/release/bench_render
run policy_focused target/release/bench_policy --adapters lora,phaselora,random_descriptors --runs 41
run policy_all target/release/bench_policy --runs 9
