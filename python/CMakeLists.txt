# python/: the `tunebench` Python module (pybind11), built beside the program:
#   PYTHONPATH=build/python /usr/bin/python3 -c "import tunebench; help(tunebench)"
pybind11_add_module(tunebench_python tunebench_module.cc)
set_target_properties(tunebench_python PROPERTIES OUTPUT_NAME tunebench
                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(tunebench_python PRIVATE tunebench_experiments)
