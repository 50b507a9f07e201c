# Benchmarks: run time against error, scaling with N and size ratio. Not run by CI.
# bench_engine needs the engine only; the others the whole stack.
add_executable(bench_engine bench_engine.cpp)
target_link_libraries(bench_engine PRIVATE resos_kernels)
file(GLOB RESOS_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
list(REMOVE_ITEM RESOS_BENCH_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/bench_engine.cpp)
foreach(src ${RESOS_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE resos_models resos_io resos_method resos_kernels TBB::tbb)
endforeach()
target_link_libraries(bench_optimise PRIVATE resos_optimise)  # the search strategies on synthetic truths (bench/README.md)
