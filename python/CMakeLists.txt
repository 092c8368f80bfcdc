# The Python interface: the compiled module sigran._sigran (pybind11, sigran_module.cpp) and the package
# around it (sigran/), assembled in the build tree's python/ folder: PYTHONPATH=build/release/python.
# Built where pybind11 and the Python headers are found (scripts/install-deps.sh installs both).
# Debian's Python (the one with numpy and matplotlib from the Debian packages), unless told otherwise.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG QUIET)
if(NOT pybind11_FOUND OR NOT Python3_Development.Module_FOUND)
  message(STATUS "sigran: pybind11 or the Python headers not found; the Python interface is not built")
  return()
endif()

set(SIGRAN_PYTHON_DIR ${CMAKE_BINARY_DIR}/python CACHE INTERNAL "The Python package's folder in the build tree")
set(SIGRAN_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} CACHE INTERNAL "The Python the module is built for")
pybind11_add_module(sigran_python sigran_module.cpp)
set_target_properties(sigran_python PROPERTIES OUTPUT_NAME _sigran LIBRARY_OUTPUT_DIRECTORY ${SIGRAN_PYTHON_DIR}/sigran)
target_link_libraries(sigran_python PRIVATE sigran sigran_warnings)
configure_file(sigran/__init__.py ${SIGRAN_PYTHON_DIR}/sigran/__init__.py COPYONLY)
# Where the package finds the program and the scripts when it runs from the build tree.
file(GENERATE OUTPUT ${SIGRAN_PYTHON_DIR}/sigran/_paths.py
     CONTENT "# Written by CMake (python/CMakeLists.txt): the program and source tree this package was built with.\nPROGRAM = \"$<TARGET_FILE:sigran_cli>\"\nSOURCE_DIR = \"${PROJECT_SOURCE_DIR}\"\n")
