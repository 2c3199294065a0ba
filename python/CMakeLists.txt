# The Python package `anglegw`: the pybind11 extension anglegw._core over the C++ rooms (codec,
# logs, calibration, replay) and the pure-Python modules beside it (anglegw/*.py), assembled in
# <build>/python so that `PYTHONPATH=build/<preset>/python /usr/bin/python3 -c 'import anglegw'`
# works after a build; installed into lib/python3/dist-packages/anglegw (Debian's layout).
#
# Debian's interpreter, not whatever `python3` is first on PATH (a pyenv shim without numpy on
# some machines): FindPython takes Python_EXECUTABLE when it is set; -DPython_EXECUTABLE=... overrides.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python interpreter the package is built for")
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)
execute_process(COMMAND ${Python_EXECUTABLE} -c "import numpy" RESULT_VARIABLE ANGLEGW_NUMPY_MISSING
                OUTPUT_QUIET ERROR_QUIET)
if(ANGLEGW_NUMPY_MISSING)
  message(WARNING "${Python_EXECUTABLE} has no numpy (Debian: python3-numpy): `import anglegw` will fail")
endif()

set(ANGLEGW_PYTHON_DIR ${CMAKE_BINARY_DIR}/python)
set(ANGLEGW_PYTHON_LIBRARIES anglegw_dbc anglegw_protocol anglegw_calib anglegw_config anglegw_eol anglegw_gateway)
# The rooms' static libraries go into a shared module: position-independent code, without
# semantic interposition (so inlining and IPA stay as in the non-PIC build the benchmarks measure).
foreach(library ${ANGLEGW_PYTHON_LIBRARIES})
  set_target_properties(${library} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_compile_options(${library} PRIVATE -fno-semantic-interposition)
endforeach()

file(GLOB ANGLEGW_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pybind11_add_module(anglegw_python_core MODULE NO_EXTRAS ${ANGLEGW_PYTHON_SOURCES})
set_target_properties(anglegw_python_core PROPERTIES OUTPUT_NAME _core
                      LIBRARY_OUTPUT_DIRECTORY ${ANGLEGW_PYTHON_DIR}/anglegw)
target_link_libraries(anglegw_python_core PRIVATE ${ANGLEGW_PYTHON_LIBRARIES} nlohmann_json::nlohmann_json)
target_compile_options(anglegw_python_core PRIVATE -fno-semantic-interposition)

# The pure-Python modules, copied beside the extension at build time.
file(GLOB ANGLEGW_PYTHON_MODULES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/anglegw/*.py)
set(ANGLEGW_PYTHON_COPIES)
foreach(module ${ANGLEGW_PYTHON_MODULES})
  get_filename_component(name ${module} NAME)
  add_custom_command(OUTPUT ${ANGLEGW_PYTHON_DIR}/anglegw/${name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${module} ${ANGLEGW_PYTHON_DIR}/anglegw/${name}
    DEPENDS ${module})
  list(APPEND ANGLEGW_PYTHON_COPIES ${ANGLEGW_PYTHON_DIR}/anglegw/${name})
endforeach()
add_custom_target(anglegw_python ALL DEPENDS anglegw_python_core ${ANGLEGW_PYTHON_COPIES})

# cmake --install (prefix /usr): /usr/lib/python3/dist-packages/anglegw, Debian's path for
# modules of every Python 3 (the extension's name carries its ABI tag). Component `python`:
# the Debian package of this build leaves it out until the package issue ships it.
set(ANGLEGW_PYTHON_INSTALL_DIR lib/python3/dist-packages/anglegw)
install(TARGETS anglegw_python_core LIBRARY DESTINATION ${ANGLEGW_PYTHON_INSTALL_DIR} COMPONENT python)
install(FILES ${ANGLEGW_PYTHON_MODULES} DESTINATION ${ANGLEGW_PYTHON_INSTALL_DIR} COMPONENT python)

