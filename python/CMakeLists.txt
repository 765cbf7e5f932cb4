# The Python module `surfsup` (python/surfsup_module.cpp), built beside the libraries when
# pybind11 and the Python headers are found (Debian: pybind11-dev, python3-dev, python3-numpy for
# the arrays). Use it from the build tree with PYTHONPATH=build/python; `cmake --install` puts it in
# <prefix>/lib/python3.X/site-packages.
pybind11_add_module(surfsup_python surfsup_module.cpp)
set_target_properties(surfsup_python PROPERTIES OUTPUT_NAME surfsup)
target_link_libraries(surfsup_python PRIVATE surfsup::design)
install(TARGETS surfsup_python
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages)
