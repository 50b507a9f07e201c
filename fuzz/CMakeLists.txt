# libFuzzer targets: the mixture reader + number distribution + setup (fuzz_mixture) and the
# command line's option checks (fuzz_options). With -DRESOS_FUZZ=ON (clang-14, libFuzzer,
# ASan+UBSan; scripts/test.sh runs them) only these are built. Otherwise the same targets are
# built with a main of their own that replays the seeds and the inputs kept in regressions/, as
# ctests of the normal (and the sanitizer) build.
set(RESOS_FUZZ_MIXTURE_SOURCES
  ${PROJECT_SOURCE_DIR}/io/mixture_file.cpp ${PROJECT_SOURCE_DIR}/resos/mixture.cpp
  ${PROJECT_SOURCE_DIR}/resos/number_distribution.cpp ${PROJECT_SOURCE_DIR}/resos/setup.cpp)

if(RESOS_FUZZ)
  set(flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_executable(fuzz_mixture fuzz_mixture.cpp ${RESOS_FUZZ_MIXTURE_SOURCES})
  target_link_libraries(fuzz_mixture PRIVATE tomlplusplus::tomlplusplus)
  add_executable(fuzz_options fuzz_options.cpp ${PROJECT_SOURCE_DIR}/io/atomic_file.cpp)
  target_link_libraries(fuzz_options PRIVATE CLI11::CLI11)
  foreach(target fuzz_mixture fuzz_options)
    target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
    target_compile_options(${target} PRIVATE ${flags})
    target_link_options(${target} PRIVATE ${flags})
  endforeach()
else()
  add_executable(fuzz_replay_mixture fuzz_mixture.cpp replay_main.cpp)
  target_link_libraries(fuzz_replay_mixture PRIVATE resos_io resos_method)
  add_executable(fuzz_replay_options fuzz_options.cpp replay_main.cpp)
  target_link_libraries(fuzz_replay_options PRIVATE resos_io CLI11::CLI11)
  add_test(NAME fuzz_replay_mixture COMMAND fuzz_replay_mixture ${PROJECT_SOURCE_DIR}/examples ${CMAKE_CURRENT_SOURCE_DIR}/regressions/mixture)
  add_test(NAME fuzz_replay_options COMMAND fuzz_replay_options ${CMAKE_CURRENT_SOURCE_DIR}/corpus/options ${CMAKE_CURRENT_SOURCE_DIR}/regressions/options)
  set_tests_properties(fuzz_replay_mixture fuzz_replay_options PROPERTIES TIMEOUT 300)
endif()
