# One doctest executable; every TEST_CASE becomes a CTest test (doctest_discover_tests).
file(GLOB RESOS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(resos_tests main.cpp ${RESOS_TEST_SOURCES})
target_link_libraries(resos_tests PRIVATE resos_optimise resos_io resos_models resos_method resos_kernels doctest::doctest TBB::tbb)
target_compile_definitions(resos_tests PRIVATE
  RESOS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  RESOS_BINARY="$<TARGET_FILE:resos>")
if(RESOS_SANITIZE)
  target_compile_definitions(resos_tests PRIVATE RESOS_SANITIZE_BUILD)  # test_golden.cpp skips its cases
endif()
add_dependencies(resos_tests resos)
if(RESOS_MPI AND MPIEXEC_EXECUTABLE)  # tests/test_mpi.cpp: mpirun -np P resos estimate
  target_compile_definitions(resos_tests PRIVATE RESOS_MPIRUN="${MPIEXEC_EXECUTABLE}")
endif()
include(doctest)
doctest_discover_tests(resos_tests PROPERTIES TIMEOUT 600)
# plot/result_plot.py on the JSON of small real runs (docs/optimise.md, "Diagrams"); needs python3-matplotlib.
add_test(NAME result_plot COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_result_plot.py $<TARGET_FILE:resos> ${PROJECT_SOURCE_DIR})
set_tests_properties(result_plot PROPERTIES TIMEOUT 600)
add_subdirectory(python)  # the Python-tool tests (MDAnalysis, ParaView, resos plot), where the tools are installed
