# The C helper that gives Python (ctypes) writers CAS, fetch-add and seq_cst stores on the shm
# segment (docs/queue.md). No dependency on the rest of the tree: the ABI is the byte layout.
add_library(drift_shm_atomics SHARED drift_shm_atomics.c)
set_target_properties(drift_shm_atomics PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
                                                   C_VISIBILITY_PRESET hidden)
if(DRIFT_WERROR)
  target_compile_options(drift_shm_atomics PRIVATE -Wall -Wextra -Werror)
endif()
install(TARGETS drift_shm_atomics LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT driftd)
