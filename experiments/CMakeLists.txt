
add_executable(sanity /tmp/sanity/main.cc)
target_link_libraries(sanity tunebench_lib)
