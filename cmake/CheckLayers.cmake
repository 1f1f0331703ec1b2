# cmake -DMVPOSE_SOURCE_DIR=<repo> -P cmake/CheckLayers.cmake
# Fails, naming the file and the include, when a source of lib/<layer>/ includes a header of a
# layer that Layers.cmake does not let it use: the layers depend one way only, and the build
# keeps them so. Runs at every build (a fraction of a second).
cmake_minimum_required(VERSION 3.18)
include(${CMAKE_CURRENT_LIST_DIR}/Layers.cmake)
set(violations "")
foreach(layer IN LISTS MVPOSE_LAYERS)
  set(allowed ${layer} ${MVPOSE_LAYER_USES_${layer}})
  string(JOIN ", " allowed_text ${allowed})
  file(GLOB sources ${MVPOSE_SOURCE_DIR}/lib/${layer}/*.h ${MVPOSE_SOURCE_DIR}/lib/${layer}/*.cpp)
  foreach(source IN LISTS sources)
    file(STRINGS ${source} includes REGEX "^#include \"[a-z_]+/")
    foreach(line IN LISTS includes)
      string(REGEX MATCH "\"([a-z_]+)/[^\"]*\"" header "${line}")
      set(included ${CMAKE_MATCH_1})
      if(included IN_LIST MVPOSE_LAYERS AND NOT included IN_LIST allowed)
        file(RELATIVE_PATH shown ${MVPOSE_SOURCE_DIR} ${source})
        string(APPEND violations
               "\n  ${shown}: #include ${header} (lib/${layer} may use: ${allowed_text})")
      endif()
    endforeach()
  endforeach()
endforeach()
if(violations)
  message(FATAL_ERROR "layer violations:${violations}")
endif()
