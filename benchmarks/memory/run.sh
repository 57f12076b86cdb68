#!/usr/bin/env bash
# Peak memory (maximum resident set size) and wall time of the largest models the
# default scenario gives (issue 9), each in its own process, measured by GNU time:
#
#     bash benchmarks/memory/run.sh
#
# Writes benchmarks/memory/memory.csv (one row per command).
set -euo pipefail
command -v milp-uav > /dev/null || { echo "milp-uav is not on PATH: install the package (pip install .) or activate its environment" >&2; exit 2; }
here=$(dirname "$0")
out="$here/memory.csv"
tmp=$(mktemp)
echo "command,peak_memory_mb,wall_s,exit_status" > "$tmp"
measure() {
    local log
    log=$(mktemp)
    set +e
    /usr/bin/time -v "$@" > /dev/null 2> "$log"
    local status=$?
    set -e
    local kb wall
    kb=$(awk -F': ' '/Maximum resident set size/ {print $2}' "$log")
    wall=$(awk -F': ' '/Elapsed \(wall clock\)/ {print $2}' "$log" \
        | awk -F: '{ if (NF == 3) print $1*3600 + $2*60 + $3; else print $1*60 + $2 }')
    echo "\"$*\",$(awk "BEGIN {printf \"%.1f\", $kb / 1024}"),$wall,$status" >> "$tmp"
    rm -f "$log"
}
measure milp-uav run
measure milp-uav run --router sp
measure milp-uav run --router milp --time-limit 120
measure milp-uav run --router cg --time-limit 120
measure milp-uav cluster --method milp --time-limit 120
measure milp-uav run --set deadline_s=240 --router sp --time-limit 120
mv "$tmp" "$out"
cat "$out"
