# The command line: one file per subcommand (setup, estimate, pack, models); the diagrams' scripts are in plot/.
file(GLOB RESOS_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(resos ${RESOS_APP_SOURCES})
target_link_libraries(resos PRIVATE resos_optimise resos_io resos_models resos_method resos_kernels CLI11::CLI11 TBB::tbb)
target_compile_definitions(resos PRIVATE RESOS_DEFAULT_MIXTURE="${PROJECT_SOURCE_DIR}/examples/fuller3.toml"
                                          RESOS_PLOT_DIR="${PROJECT_SOURCE_DIR}/plot")
if(RESOS_MPI)
  target_link_libraries(resos PRIVATE resos_farm)  # mpirun -np P resos estimate (docs/cluster.md)
endif()
