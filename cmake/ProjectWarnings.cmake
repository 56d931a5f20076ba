# rlg_project_options(<target>): warnings as errors and the floating-point
# rules that make results reproducible for the project's own targets.
#
# -ffp-contract=off: no fused multiply-add, so a build with or without FMA
# hardware (or a vector clone of a loop) rounds exactly the same way.
function(rlg_project_options target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
    -Wdouble-promotion -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
    -Wnull-dereference -Werror
    -ffp-contract=off -fno-fast-math)
endfunction()
