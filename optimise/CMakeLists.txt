# The optimiser (docs/optimise.md): the space of component shares, the CPM surrogate, the response
# surface and the search, and the RESOS estimate of one candidate with common random numbers.
file(GLOB RESOS_OPTIMISE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(resos_optimise STATIC ${RESOS_OPTIMISE_SOURCES})
target_include_directories(resos_optimise PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(resos_optimise PUBLIC resos_io resos_models resos_method Eigen3::Eigen)
