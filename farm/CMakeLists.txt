# The MPI transport of the estimate's task farm (RESOS_MPI, docs/cluster.md).
add_library(resos_farm STATIC mpi_farm.cpp)
target_include_directories(resos_farm PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(resos_farm PUBLIC resos_io resos_method MPI::MPI_CXX)
target_compile_definitions(resos_farm PUBLIC RESOS_HAVE_MPI)
