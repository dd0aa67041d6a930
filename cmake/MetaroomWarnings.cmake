# Warnings for our own code, set in one place. Third-party headers come in through imported
# targets, whose include directories CMake marks SYSTEM, so their warnings do not fail our build.
add_library(metaroom_warnings INTERFACE)
target_compile_options(metaroom_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
    -Wold-style-cast -Wcast-align -Woverloaded-virtual -Wnull-dereference -Werror>)

# metaroom_target(NAME) applies the project's warnings to one of our targets.
function(metaroom_target name)
  target_link_libraries(${name} PRIVATE metaroom_warnings)
endfunction()
