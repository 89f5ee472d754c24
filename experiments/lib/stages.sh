# Shared helpers of the experiments/*.sh pipelines (sourced; they read $OUT and $bin).
# timed_in DIR NAME CMD...: runs CMD, appends "NAME<TAB>CPU-s<TAB>wall-s<TAB>loadavg" to DIR/cpu.tsv.
timed_in() { # out dir, stage name, then the command
  local out=$1 name=$2; shift 2
  local start; start=$(date +%s)
  /usr/bin/time -f "%U %S" -o "$out/.time_$name" "$@"
  read -r u s < "$out/.time_$name"
  printf '%s\t%s\t%s\t%s\n' "$name" "$(echo "$u + $s" | bc)" "$(( $(date +%s) - start ))" "$(cut -d' ' -f1-3 /proc/loadavg)" >> "$out/cpu.tsv"
}
# timed NAME CMD...: timed_in "$OUT" NAME CMD...
timed() { timed_in "$OUT" "$@"; }
# stage NAME TRAIN-ARGS...: one resumable `train` run into $OUT/NAME (skipped once DONE exists).
stage() { # name, then the train arguments
  local name=$1; shift
  local dir="$OUT/$name"
  if [ -f "$dir/DONE" ]; then echo "[$name] done"; return; fi
  local resume=""
  [ -d "$dir/checkpoint" ] && resume="--resume"
  timed "$name" $bin/train "$@" --out "$dir" $resume
  touch "$dir/DONE"
}
scene_of() { case $1 in spatial) echo scenes/libero_spatial_0.toml;; piper) echo scenes/piper_red_cube.toml;; esac; }
# evaluate_target NAME POLICY EPISODES SEED [ROLLOUT-ARGS...]: `rollout --json` of POLICY ("" = the
# scripted expert) on $target_scene into $OUT/NAME.jsonl (skipped once it exists); prints k/n.
evaluate_target() { # name, policy ("" = the scripted expert), episodes, first seed, extra rollout args
  local f=$OUT/$1.jsonl
  if [ ! -f "$f" ]; then
    local p=()
    [ -n "$2" ] && p=(--policy "$2")
    timed "$1" $bin/rollout --scene "$target_scene" --episodes "$3" --seed "$4" "${p[@]}" "${@:5}" --json > "$f.tmp"
    grep '^{' "$f.tmp" > "$f"; rm "$f.tmp"
  fi
  echo "$1: $(grep -c '"success":true' "$f")/$3"
}
