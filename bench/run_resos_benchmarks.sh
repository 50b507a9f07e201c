#!/usr/bin/env bash
# RESOS benchmarks of the estimate issue; writes bench/results/resos-*.json and a log.
# Usage: bash bench/run_resos_benchmarks.sh [BUILD_DIR] [section ...]
# sections: fuller fuller_fast jobs fuller3_045 fuller3_m fuller3_1e6 fuller_1e6 fuller_naive wide wide_fast wide_200k fuller3_direct convergence preset_n fuller_1e6_standard window wide_window wide_convergence wide_ratio glass_default default_1e6 (default: fuller fuller_naive wide)
set -uo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}; shift || true
sections=${*:-fuller fuller_naive wide}
resos=$build/app/resos; out=bench/results; mkdir -p "$out"
log=$out/resos.log
run() {  # run NAME ARGS...: one estimate, JSON to results/resos-NAME.json, timing to the log
  local name=$1; shift
  echo "# $(date -u +%FT%TZ) load $(cut -d' ' -f1-3 /proc/loadavg): $resos $*" >> "$log"
  /usr/bin/time -f "wall %e s, user %U s, max rss %M kB" -a -o "$log" "$resos" "$@" --quiet --json "$out/resos-$name.json" >> "$log" 2>&1
}
for s in $sections; do
  case $s in
    fuller)        # the original study's setup: N = 50 000, 6 fractions, active share 0.51
      for m in fuller1 fuller2 fuller3; do run "$m" estimate examples/$m.toml --n 50000 --fractions 6 --active-share 0.51 --repeat ${REPEAT:-5} --seed 1; done ;;
    glass_default) # the six glass-bead mixtures with the default settings (N = 50 000 raised per sample to the box target, default setup, standard), R = 3
      for m in ${GLASS:-fuller1 fuller2 fuller3 bidisperse1 bidisperse2 tridisperse}; do run "$m-default" estimate examples/$m.toml --repeat ${REPEAT:-3} --seed 1; done ;;
    default_1e6)   # the reference of the default estimate: Fuller1-3 with the default setup at N = 10^6 (a given --n: every sample holds 10^6), R = 1
      for m in ${DEFAULT_1E6:-fuller1 fuller2 fuller3}; do run "$m-default-n1000000" estimate examples/$m.toml --n 1000000 --seed 1; done ;;
    fuller_fast)   # the same with the fast preset (the preset of the N = 10^6 runs below)
      for m in fuller1 fuller2 fuller3; do run "$m-fast" estimate examples/$m.toml --n 50000 --fractions 6 --active-share 0.51 --repeat ${REPEAT:-5} --seed 1 --accuracy fast; done ;;
    jobs)          # repetitions side by side (--jobs 2, one thread each) against one at a time with both threads; Fuller3, R = 4
      for round in 1 2; do
        run fuller3-jobs1-r$round estimate examples/fuller3.toml --n 50000 --fractions 6 --active-share 0.51 --repeat 4 --seed 1
        run fuller3-jobs2-r$round estimate examples/fuller3.toml --n 50000 --fractions 6 --active-share 0.51 --repeat 4 --seed 1 --jobs 2
      done ;;
    fuller3_045)   # Fuller3 with the window limit 0.45: fraction 1 keeps the 10 mm beads (d_max/L 0.42), as in the original study
      run fuller3-dmax045 estimate examples/fuller3.toml --n 50000 --fractions 6 --active-share 0.51 --dmax-over-l 0.45 --repeat ${REPEAT:-5} --seed 1 ;;
    fuller_naive)  # the same without boundary spheres (naive hierarchical estimate)
      for m in fuller1 fuller2 fuller3; do run "$m-naive" estimate examples/$m.toml --n 50000 --fractions 6 --active-share 0.51 --repeat ${REPEAT:-2} --seed 1 --no-boundary; done ;;
    wide)          # the wide concrete-like mixture, about 30 fractions
      run wide-50k estimate examples/concrete_wide.toml --n 50000 --active-share 0.5 --seed 1
      run wide-50k-fast estimate examples/concrete_wide.toml --n 50000 --active-share 0.5 --seed 1 --accuracy fast
      [ "${WIDE_200K:-0}" = 1 ] && run wide-200k${WIDE_200K_ACCURACY:+-$WIDE_200K_ACCURACY} estimate examples/concrete_wide.toml --n 200000 --active-share 0.5 --seed 1 \
        --accuracy ${WIDE_200K_ACCURACY:-standard} --resume "${WIDE_200K_RESUME:-/tmp/resos-resume-wide-200k-${WIDE_200K_ACCURACY:-standard}}" ;;
    wide_200k)     # only the N = 200 000 run of the wide mixture (WIDE_200K_ACCURACY=fast for the fast preset)
      run wide-200k${WIDE_200K_ACCURACY:+-$WIDE_200K_ACCURACY} estimate examples/concrete_wide.toml --n 200000 --active-share 0.5 --seed 1 \
        --accuracy ${WIDE_200K_ACCURACY:-standard} --resume "${WIDE_200K_RESUME:-/tmp/resos-resume-wide-200k-${WIDE_200K_ACCURACY:-standard}}" ;;
    wide_fast)     # the wide mixture with the fast preset only
      run wide-50k-fast estimate examples/concrete_wide.toml --n 50000 --active-share 0.5 --seed 1 --accuracy fast ;;
    fuller3_direct) # a direct packing of Fuller3 (DIRECT_MIX=fuller2 for another mixture) with 10^6 spheres (DIRECT_N, DIRECT_ACCURACY)
      dn=${DIRECT_N:-1000000}; dm=${DIRECT_MIX:-fuller3}
      echo "# $(date -u +%FT%TZ): pack $dm n $dn" >> "$log"
      /usr/bin/time -f "wall %e s, user %U s, max rss %M kB" -a -o "$log" "$resos" pack examples/$dm.toml --n $dn --accuracy ${DIRECT_ACCURACY:-standard} --quiet --json "$out/resos-$dm-direct-$dn${DIRECT_ACCURACY:+-$DIRECT_ACCURACY}.json" >> "$log" 2>&1 ;;
    fuller3_m)     # time against error in m on Fuller3 (N = 50 000, R = 3): effective m 2 / 3 (default) / 5 / 6
      run fuller3-m3 estimate examples/fuller3.toml --n 50000 --fractions 3 --active-share 0.51 --repeat 3 --seed 1
      run fuller3-m6 estimate examples/fuller3.toml --n 50000 --fractions 6 --active-share 0.51 --repeat 3 --seed 1
      run fuller3-m10 estimate examples/fuller3.toml --n 50000 --fractions 10 --active-share 0.51 --repeat 3 --seed 1
      run fuller3-per-class estimate examples/fuller3.toml --n 50000 --fraction-per-class --repeat 3 --seed 1 ;;
    fuller_1e6|fuller3_1e6|fuller_1e6_standard) # RESOS at N = 10^6: the Fuller errors without most of the small box, and the method
                   # against the direct packing at equal N. Preset fast (the direct packing's), or standard for fuller_1e6_standard.
                   # Mixtures: fuller3_1e6 Fuller3; fuller_1e6 FULLER_1E6 (default fuller1 fuller2); fuller_1e6_standard
                   # FULLER_1E6_STANDARD (default fuller3; 35 min here). REPEAT_1E6=2 adds a repetition through the resume directories.
      acc=fast; mixes=${FULLER_1E6:-fuller1 fuller2}
      [ "$s" = fuller3_1e6 ] && mixes=fuller3
      [ "$s" = fuller_1e6_standard ] && acc=standard && mixes=${FULLER_1E6_STANDARD:-fuller3}
      for m in $mixes; do
        run $m-n1000000-$acc estimate examples/$m.toml --n 1000000 --fractions 6 --active-share 0.51 --seed 1 --accuracy $acc --repeat ${REPEAT_1E6:-1} \
          --resume "/tmp/resos-resume-$m-1e6-$acc"
      done ;;
    convergence)   # time against error: N and m on Fuller3
      for n in 10000 50000 200000; do run "fuller3-n$n" estimate examples/fuller3.toml --n $n --fractions 6 --active-share 0.51 --repeat 3 --seed 1; done ;;
    preset_n)      # fast against standard as N grows: Fuller3 at 2·10^5 with the fast preset (seed 1: the samples of the standard run's repetitions)
      run fuller3-n200000-fast estimate examples/fuller3.toml --n 200000 --fractions 6 --active-share 0.51 --repeat ${REPEAT:-1} --seed 1 --accuracy fast ;;
    window)        # the boundary window's effect: d_max/L limit on Fuller2 and Fuller3 (N = 50 000) and the wide mixture (N = 20 000)
      for lim in 0.25 0.3 0.4 0.45; do for m in fuller2 fuller3; do
        run "$m-window$lim" estimate examples/$m.toml --n 50000 --fractions 6 --active-share 0.51 --dmax-over-l $lim --repeat ${REPEAT:-1} --seed 1
      done; done
      for lim in 0.25 0.4; do
        run "wide-window$lim" estimate examples/concrete_wide.toml --n 20000 --active-share 0.5 --dmax-over-l $lim --seed 1
      done ;;
    wide_window)   # the window on the wide mixture, fast preset: d_max/L limit 0.2–0.45 at N = 20 000
      for lim in 0.2 0.3 0.4 0.45; do
        run "wide-20k-fast-window$lim" estimate examples/concrete_wide.toml --n 20000 --active-share 0.5 --dmax-over-l $lim --seed 1 --accuracy fast
      done ;;
    wide_convergence) # time against error on the wide mixture, fast preset: R = 3 at N = 10^4 for K/N 0.4, 0.5, 0.6
      for share in 0.4 0.5 0.6; do
        run "wide-10k-fast-share$share" estimate examples/concrete_wide.toml --n 10000 --active-share $share --repeat ${REPEAT:-3} --seed 1 --accuracy fast
      done ;;
    wide_ratio)    # the window ratio ρ set by hand on the wide mixture (N = 20 000 and 50 000)
      for rho in ${RHOS:-5 10}; do
        run "wide-20k-rho$rho" estimate examples/concrete_wide.toml --n 20000 --active-share 0.5 --boundary-ratio $rho --seed 1
      done
      run "wide-50k-rho10" estimate examples/concrete_wide.toml --n 50000 --active-share 0.5 --boundary-ratio 10 --seed 1 ;;
  esac
done
