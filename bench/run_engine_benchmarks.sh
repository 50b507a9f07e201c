#!/usr/bin/env bash
# Engine benchmarks of the foundation issue; writes bench/results/engine-*.jsonl.
# Usage: bash bench/run_engine_benchmarks.sh [BUILD_DIR] [section ...]
# sections: accuracy polydisperse law ratios speed large kernel settings (default: all)
set -uo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}; shift || true
sections=${*:-accuracy polydisperse law ratios speed large kernel settings}
out=bench/results; mkdir -p "$out"
engine=$build/bench/bench_engine; resos=$build/app/resos; kernels=$build/bench/bench_kernels
stamp() { echo "# $(date -u +%FT%TZ) load $(cut -d' ' -f1-3 /proc/loadavg) $(nproc) cores" ; }
timed() {  # timed FILE CMD...: one JSON line of the command plus wall/user/maxrss from /usr/bin/time
  local f=$1; shift
  rm -f /tmp/resos-p.json
  /usr/bin/time -f '{"wall_s":%e,"user_s":%U,"max_rss_kb":%M}' -o /tmp/resos-time.$$ "$@" > /tmp/resos-out.$$ 2>/dev/null
  local result; result=$(tail -n 1 /tmp/resos-out.$$)
  # resos pack --quiet prints nothing: its result is the JSON file it wrote (one line here).
  [ -z "$result" ] && [ -f /tmp/resos-p.json ] && result=$(tr -d '\n' < /tmp/resos-p.json)
  printf '{"cmd":"%s","result":%s,"time":%s}\n' "$*" "${result:-null}" "$(cat /tmp/resos-time.$$)" >> "$f"
}
for s in $sections; do
  f=$out/engine-$s.jsonl; stamp > "$f"
  case $s in
    accuracy)      # monodisperse N = 10^4, 5 seeds, default (standard) protocol
      for seed in 1 2 3 4 5; do timed "$f" "$engine" --n 10000 --dist mono --seed $seed; done ;;
    polydisperse)  # log-normal radii δ = 0.2, 0.3 against monodisperse, same N and seeds
      for seed in 1 2 3; do for d in mono lognormal:0.2 lognormal:0.3; do
        timed "$f" "$engine" --n 10000 --dist $d --seed $seed; done; done
      # broad PSDs: log-uniform number density over 1, 2 and 3 decades (adding fines must not lower φ)
      for seed in 1 2 3; do for d in numpow:10:1 numpow:100:1 numpow:1000:1; do
        timed "$f" "$engine" --n 10000 --dist $d --seed $seed; done; done
      # the annealed settle on and off: log-normal 0.3 and the Fuller1 glass-bead PSD (4 sizes by volume)
      for seed in 1 2 3; do for d in lognormal:0.3 classes:0.444/37.95,0.940/18.06,1.552/16.13,2.963/27.86; do
        for a in on off; do timed "$f" "$engine" --n 10000 --dist $d --seed $seed --anneal $a; done; done; done ;;
    law)           # the contact law: weighted (default) against the plain law U = Σ δ² (docs/engine.md, "Forces"), standard protocol
      for seed in 1 2 3; do for d in lognormal:0.3 numpow:100:1 classes:0.444/37.95,0.940/18.06,1.552/16.13,2.963/27.86 classes:1/38.86,6.4/61.14; do
        for l in weighted plain; do timed "$f" "$engine" --n 10000 --dist $d --seed $seed --law $l; done; done; done
      for l in weighted plain; do  # Fuller3's six bead sizes (size ratio 23)
        timed "$f" "$engine" --n 50000 --dist classes:0.444/20.56,0.940/9.78,1.552/8.74,2.963/15.09,6.003/23.18,10.022/22.66 --seed 1 --law $l; done ;;
    ratios)        # time per sphere per step at size ratio 1, 10, 100, 1000 (number ∝ 1/d), same N;
                   # three rounds, interleaved, so a slow minute of this shared machine hits all ratios
      for round in 1 2 3; do for r in 1 10 100 1000; do
        d=numpow:$r:1; [ $r = 1 ] && d=mono
        timed "$f" "$engine" --n 50000 --dist $d --seed 1 --refine 0; done; done ;;
    speed)         # wall time of resos pack
      timed "$f" "$resos" pack examples/monodisperse.toml --n 10000 --quiet --json /tmp/resos-p.json
      timed "$f" "$resos" pack examples/monodisperse.toml --n 10000 --accuracy fast --quiet --json /tmp/resos-p.json
      timed "$f" "$resos" pack examples/monodisperse.toml --n 50000 --quiet --json /tmp/resos-p.json
      timed "$f" "$engine" --n 50000 --dist numpow:100:1 --seed 1 ;;
    large)         # time per sphere for N = 10^4, 10^5, 10^6 and peak memory
      for n in 10000 100000 1000000; do timed "$f" "$engine" --n $n --dist mono --seed 1 --refine 0; done
      timed "$f" "$resos" pack examples/monodisperse.toml --n 1000000 --quiet --json /tmp/resos-p.json ;;
    kernel)        # pair evaluations per second per core
      for t in 1 2; do timed "$f" "$kernels" --n 100000 --threads $t --repeat 100; done ;;
    settings)      # time against error: accuracy settings at N = 10^4 and 5·10^4
      for n in 10000 50000; do
        timed "$f" "$engine" --n $n --dist mono --seed 1 --refine 0
        timed "$f" "$engine" --n $n --dist mono --seed 1 --refine 2e-3 --dphi 5e-4
        timed "$f" "$engine" --n $n --dist mono --seed 1 --refine 1e-3 --dphi 1e-4 --quench 3000 --budget 4000 --anneal-decay 0.9998
        timed "$f" "$engine" --n $n --dist lognormal:0.3 --seed 1 --refine 0
        timed "$f" "$engine" --n $n --dist lognormal:0.3 --seed 1 --refine 2e-3 --dphi 5e-4
        timed "$f" "$engine" --n $n --dist lognormal:0.3 --seed 1 --refine 1e-3 --dphi 1e-4 --quench 3000 --budget 4000
        timed "$f" "$engine" --n $n --dist lognormal:0.3 --seed 1 --refine 2e-3 --dphi 5e-4 --anneal on
      done ;;
  esac
done
rm -f /tmp/resos-out.$$ /tmp/resos-time.$$
