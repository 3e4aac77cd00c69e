# Common compile settings for every drift-rt target.
set(DRIFT_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
    -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual -Wnull-dereference
    -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)

function(drift_target_defaults tgt)
  target_compile_features(${tgt} PUBLIC cxx_std_20)
  target_compile_options(${tgt} PRIVATE ${DRIFT_WARNINGS})
  if(DRIFT_WERROR)
    target_compile_options(${tgt} PRIVATE -Werror)
  endif()
endfunction()

# Third-party headers (Eigen, OpenCV, gtest) are included as SYSTEM so their warnings stay theirs.
