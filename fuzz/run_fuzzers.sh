#!/usr/bin/env bash
# Runs each libFuzzer target of fuzz/ for SECONDS (default 60) with ASan+UBSan, from its seeds
# (examples/ for the mixture reader, fuzz/corpus/TARGET) and the inputs kept in
# fuzz/regressions/TARGET. A crash, a hang (an input over 10 s) or a sanitizer report fails the
# run; the input that found it is copied to fuzz/regressions/TARGET, where the replay ctests of
# the normal build run it from then on (commit it with the fix). Prints executions per second
# and coverage (cov: edges, ft: features) of each target. fuzz/mixture.dict gives the mutations
# the mixture format's keys.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
cmake -S . -B build-fuzz -G Ninja -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRESOS_FUZZ=ON > /dev/null
cmake --build build-fuzz -j "$(nproc)"
status=0
for target in mixture options; do
  work=build-fuzz/corpus/$target artifacts=build-fuzz/artifacts/$target log=build-fuzz/fuzz_$target.log
  mkdir -p "$work" "$artifacts" "fuzz/regressions/$target"
  rm -f "$artifacts"/*
  seeds=() extra=()
  [ "$target" = mixture ] && seeds+=(examples) && extra+=(-dict=fuzz/mixture.dict)
  for d in "fuzz/corpus/$target" "fuzz/regressions/$target"; do [ -d "$d" ] && seeds+=("$d"); done
  if ASAN_OPTIONS=abort_on_error=0:detect_leaks=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
     "build-fuzz/fuzz/fuzz_$target" "$work" "${seeds[@]}" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=4096 \
       -max_len=8192 -print_final_stats=1 -artifact_prefix="$artifacts/" "${extra[@]}" > "$log" 2>&1; then
    echo "fuzz_$target: $(grep -E '^#[0-9]+[[:space:]]+DONE' "$log" | tail -1) ($(grep 'stat::average_exec_per_sec' "$log" | awk '{print $2}') exec/s)"
  else
    status=1
    echo "fuzz_$target: FAILED, see $log:"
    grep -E 'ERROR|runtime error|broken property|SUMMARY|Test unit written' "$log" | head -20
    for f in "$artifacts"/*; do [ -f "$f" ] && cp "$f" "fuzz/regressions/$target/" && echo "kept $f in fuzz/regressions/$target/"; done
  fi
done
exit "$status"
