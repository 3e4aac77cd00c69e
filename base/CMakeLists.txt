# drift::base — the bottom layer: Result, clocks, the SPSC ring, the word seqlock, a futex, shm mapping,
# process liveness, FNV-1a/alignment, the cache-line size and the fixed capacities. It depends on
# nothing of drift-rt (only libc, librt and threads), so every folder may use it.
add_library(drift_base shm_mapping.cpp process.cpp)
add_library(drift::base ALIAS drift_base)
target_include_directories(drift_base PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(drift_base PUBLIC Threads::Threads rt)
drift_target_defaults(drift_base)
