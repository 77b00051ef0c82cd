# evo_client for Python (docs/PYTHON.md): the package evo_client in this build directory, made of its hand-written
# modules, the presets, and the messages and stub of proto/evo/v1 generated into evo_client.v1 by protoc and
# grpc_python_plugin (Debian's protobuf-compiler-grpc, beside the C++ plugin), for Debian's python3-grpcio and
# python3-protobuf. `cmake --install` copies the package to EVO_PYTHON_INSTALL_DIR.
find_package(Protobuf REQUIRED)
find_program(EVO_GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)
# Debian's python3-* packages are there for Debian's interpreter only, which a python3 earlier on PATH (pyenv,
# a virtualenv) does not see: /usr/bin first
find_program(EVO_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(EVO_PYTHON python3 REQUIRED)
execute_process(
  COMMAND ${EVO_PYTHON} -c
    "import os, sysconfig; print(os.path.relpath(sysconfig.get_path('purelib'), sysconfig.get_path('data')))"
  OUTPUT_VARIABLE evo_python_site OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
set(EVO_PYTHON_INSTALL_DIR ${evo_python_site} CACHE PATH
  "where cmake --install puts evo_client, under CMAKE_INSTALL_PREFIX unless absolute (default: EVO_PYTHON's site dir)")
# what PYTHONPATH names to import evo_client from the build tree (tests, examples)
set(EVO_PYTHON_PACKAGE_ROOT ${CMAKE_CURRENT_BINARY_DIR} CACHE INTERNAL "")

set(package ${CMAKE_CURRENT_BINARY_DIR}/evo_client)

# the hand-written modules and the presets, copied (and copied again when they change)
foreach(module evo_client/__init__.py evo_client/v1/__init__.py)
  configure_file(${module} ${CMAKE_CURRENT_BINARY_DIR}/${module} COPYONLY)
endforeach()
foreach(file IN LISTS EVO_PRESET_FILES)
  get_filename_component(name ${file} NAME)
  configure_file(${file} ${package}/presets/${name} COPYONLY)
endforeach()

# the generated modules: protoc writes evo/v1/NAME_pb2.py and NAME_pb2_grpc.py, which import each other as the
# top-level package evo.v1; relative_imports.cmake copies them into evo_client/v1 importing each other relatively
set(protoc_out ${CMAKE_CURRENT_BINARY_DIR}/protoc)
set(generated "")
foreach(proto IN LISTS EVO_PROTO_SOURCES)
  get_filename_component(name ${proto} NAME_WE)
  list(APPEND generated ${package}/v1/${name}_pb2.py ${package}/v1/${name}_pb2_grpc.py)
endforeach()
add_custom_command(
  OUTPUT ${generated}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${protoc_out}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${protoc_out}
  COMMAND protobuf::protoc
    --proto_path=${PROJECT_SOURCE_DIR}/proto
    --python_out=${protoc_out}
    --grpc_python_out=${protoc_out}
    --plugin=protoc-gen-grpc_python=${EVO_GRPC_PYTHON_PLUGIN}
    ${EVO_PROTO_SOURCES}
  COMMAND ${CMAKE_COMMAND} -DFROM=${protoc_out}/evo/v1 -DTO=${package}/v1 -P
    ${CMAKE_CURRENT_SOURCE_DIR}/relative_imports.cmake
  DEPENDS ${EVO_PROTO_SOURCES} relative_imports.cmake
  COMMENT "protoc: the Python modules of evo/v1 (evo_client.v1)")
add_custom_target(evo_python_client ALL DEPENDS ${generated})

install(DIRECTORY ${package} DESTINATION ${EVO_PYTHON_INSTALL_DIR} COMPONENT python PATTERN __pycache__ EXCLUDE)
