#!/usr/bin/env bash
# The validation of resos optimise (issue 17, bench/README.md "Optimise (issue 17)"): writes
# bench/results/optimise-NAME.json with its diagram (.svg, .png) and the times to a log.
# Usage: bash bench/run_optimise_validation.sh [BUILD_DIR] [section ...]
# sections: bidisperse1 bidisperse2 (the glass-bead pairs, coarse share 0–100 % in 10 % steps),
#   tridisperse (search on the ternary), wide (search on the wide example's three components),
#   pair_search (a two-component search, for its time); N by N_PAIRS, N_THREE, N_WIDE.
# THREADS and JOBS (default 1 and 1) set --threads and --jobs.
# The evaluations are kept in $RESUME_ROOT/NAME (default /tmp/resos-optimise-bench): rerun to resume.
set -uo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}; shift || true
sections=${*:-bidisperse1 bidisperse2 tridisperse wide}
resos=$build/app/resos; out=bench/results; mkdir -p "$out"
log=$out/optimise.log
resume=${RESUME_ROOT:-/tmp/resos-optimise-bench}
run() {  # run NAME MIXTURE ARGS...: one optimisation, JSON + diagrams to results/optimise-NAME.*
  local name=$1 mixture=$2; shift 2
  echo "# $(date -u +%FT%TZ) load $(cut -d' ' -f1-3 /proc/loadavg): $resos optimise $mixture $* --threads ${THREADS:-1} --jobs ${JOBS:-1}" >> "$log"
  /usr/bin/time -f "$name: wall %e s, user %U s, max rss %M kB" -a -o "$log" "$resos" optimise "$mixture" "$@" --seed 1 --threads ${THREADS:-1} --jobs ${JOBS:-1} \
    --resume "$resume/$name" --json "$out/optimise-$name.json" --plot "$out/optimise-$name.svg" > "$out/optimise-$name.txt" 2>&1
  /usr/bin/python3 plot/result_plot.py "$out/optimise-$name.json" -o "$out/optimise-$name.png"
  tail -6 "$out/optimise-$name.txt" >> "$log"
}
for s in $sections; do
  case $s in
    bidisperse1) run bidisperse1-grid bench/optimise/bidisperse1_pair.toml --grid 10 --n ${N_PAIRS:-20000} --repeat 3 ;;
    bidisperse2) run bidisperse2-grid bench/optimise/bidisperse2_pair.toml --grid 10 --n ${N_PAIRS:-20000} --repeat 3 ;;
    pair_search) run bidisperse2-search bench/optimise/bidisperse2_pair.toml --n ${N_PAIRS:-20000} --repeat 2 ;;
    tridisperse) run tridisperse-search bench/optimise/tridisperse_three.toml --n ${N_THREE:-20000} --repeat 2 ;;
    wide)        run wide-search examples/concrete_wide.toml --n ${N_WIDE:-20000} --repeat 2 --accuracy fast --evaluations ${K_WIDE:-10} ;;
    *) echo "unknown section $s" >&2 ;;
  esac
done
