# Copies the Python modules that protoc generated for evo/v1 from FROM to TO, turning their imports of each other
# ("from evo.v1 import X") into relative ones ("from . import X"), so that they work as evo_client.v1 and no
# top-level package evo is installed.
#   cmake -DFROM=protoc-out/evo/v1 -DTO=evo_client/v1 -P relative_imports.cmake
file(GLOB modules ${FROM}/*.py)
foreach(module IN LISTS modules)
  file(READ ${module} text)
  string(REGEX REPLACE "(^|\n)from evo\\.v1 import " "\\1from . import " text "${text}")
  get_filename_component(name ${module} NAME)
  file(WRITE ${TO}/${name} "${text}")
endforeach()
