# The packing engine: flat arrays and loops, nothing above it sees grid levels or list layout.
file(GLOB RESOS_KERNEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(resos_kernels STATIC ${RESOS_KERNEL_SOURCES})
target_include_directories(resos_kernels PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(resos_kernels PUBLIC OpenMP::OpenMP_CXX TBB::tbb)
# sqrt and floor without errno handling vectorise; results are unchanged for finite inputs.
target_compile_options(resos_kernels PRIVATE -fno-math-errno -fno-trapping-math)
# The pair law loads each neighbour's centre and radius by index. GCC vectorises those loads
# as gathers (vgatherdpd), which on this Zen 5 took 1.2-1.3x the time of the scalar loads and
# inserts it emits without them (bench/README.md, session 32). The same values, so the same bits.
# Where the compiler knows the flag (GCC 12 and later on x86).
include(CheckCXXCompilerFlag)
set(RESOS_NO_GATHER_FLAG "-mtune-ctrl=^use_gather_2parts,^use_gather_4parts,^use_gather")
check_cxx_compiler_flag("${RESOS_NO_GATHER_FLAG}" RESOS_HAVE_NO_GATHER_FLAG)
if(RESOS_HAVE_NO_GATHER_FLAG)
  set_source_files_properties(forces.cpp PROPERTIES COMPILE_OPTIONS "${RESOS_NO_GATHER_FLAG}")
endif()
if(RESOS_OFFLOAD)
  resos_enable_offload(resos_kernels)
elseif(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # The device kernels' target regions run on the host. Without this, a GCC that has an
  # offload compiler installed (gcc-12-offload-nvptx) would also build them for the GPU.
  target_compile_options(resos_kernels PUBLIC -foffload=disable)
  target_link_options(resos_kernels PUBLIC -foffload=disable)
endif()
