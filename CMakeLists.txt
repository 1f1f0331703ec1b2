cmake_minimum_required(VERSION 3.18)
project(mvpose VERSION 0.1.0 LANGUAGES CXX)

# The library (lib/, one static library per layer), one executable (apps/), one test binary
# (tests/).
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MVPOSE_BUILD_TESTS "Build the GoogleTest suite" ON)
# Sanitizers for every target, e.g. -DMVPOSE_SANITIZE=address,undefined (scripts/sanitize.sh runs
# the whole suite so). Undefined behaviour stops the program instead of printing and going on.
set(MVPOSE_SANITIZE "" CACHE STRING "Comma-separated -fsanitize= checks for every target")
# libFuzzer targets for every parser of user files (fuzz/, scripts/fuzz.sh); clang only.
option(MVPOSE_FUZZ "Build the libFuzzer targets (needs clang)" OFF)

if(MVPOSE_SANITIZE)
  add_compile_options(-fsanitize=${MVPOSE_SANITIZE} -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${MVPOSE_SANITIZE})
endif()
if(MVPOSE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "MVPOSE_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++), not "
                        "${CMAKE_CXX_COMPILER_ID}")
  endif()
  # Coverage feedback from all of mvpose's code; the fuzzer's main only in the targets.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# ccache, with the sloppiness a precompiled header needs to get cache hits.
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER
      ${CMAKE_COMMAND} -E env
      CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
      ${CCACHE_PROGRAM})
endif()

# Debian's libtorch-dev by default; a CUDA LibTorch 2.x with -DTorch_DIR=...
find_package(Torch REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
# at::parallel_for is a template in LibTorch's headers: where LibTorch's parallel backend is
# OpenMP (Debian's and PyTorch's builds), it splits work between threads only in code compiled
# with OpenMP, and runs on the calling thread in code compiled without, whatever
# at::set_num_threads says. mvpose's own parallel loops (the fused DLT-SII) need it.
find_package(OpenMP)
if(NOT OpenMP_CXX_FOUND)
  message(WARNING "OpenMP not found: mvpose's own parallel loops (the fused DLT-SII) will run on "
                  "one thread")
endif()
# Other tools' calibration files (`mvpose rig import`, lib/data/rig_import.cpp): anipose writes
# TOML, CMU Panoptic JSON; Debian's parsers rather than hand-written ones.
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# libjpeg itself (the one OpenCV decodes with): its warnings about corrupt data become errors.
find_package(JPEG REQUIRED)

set(MVPOSE_WARNINGS -Wall -Wextra)
# Warnings in mvpose's own code fail the build where it is on (scripts/test.sh, and so CI).
option(MVPOSE_WERROR "Treat warnings in mvpose's own code as errors" OFF)
if(MVPOSE_WERROR)
  list(APPEND MVPOSE_WARNINGS -Werror)
endif()

# One static library per layer of lib/ (cmake/Layers.cmake), each linked to the layers it may
# use; a check at every build fails when a source includes a layer it may not use.
include(${PROJECT_SOURCE_DIR}/cmake/Layers.cmake)
add_custom_target(mvpose_layers ALL
  COMMAND ${CMAKE_COMMAND} -DMVPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR}
          -P ${PROJECT_SOURCE_DIR}/cmake/CheckLayers.cmake
  COMMENT "Checking the includes of lib/ against cmake/Layers.cmake")
foreach(layer IN LISTS MVPOSE_LAYERS)
  file(GLOB MVPOSE_LAYER_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/lib/${layer}/*.cpp)
  add_library(mvpose_${layer} STATIC ${MVPOSE_LAYER_SOURCES})
  add_dependencies(mvpose_${layer} mvpose_layers)
  target_compile_options(mvpose_${layer} PRIVATE ${MVPOSE_WARNINGS})
  foreach(used IN LISTS MVPOSE_LAYER_USES_${layer})
    target_link_libraries(mvpose_${layer} PUBLIC mvpose_${used})
  endforeach()
  if(layer STREQUAL "core")
    # torch/torch.h costs seconds per translation unit: compile it once, for every target.
    target_precompile_headers(mvpose_core PRIVATE ${PROJECT_SOURCE_DIR}/lib/pch.h)
  else()
    target_precompile_headers(mvpose_${layer} REUSE_FROM mvpose_core)
  endif()
endforeach()
# The fused DLT-SII kernel is plain arithmetic: without errno, the compiler vectorises its square
# roots across a pack of points; it includes no LibTorch, so it needs no precompiled header. It is
# built twice on x86-64, portable and for AVX2, and runs the fastest the CPU has; without fused
# multiply-adds both give the same bits, so a result does not depend on the machine. (-Wno-psabi:
# GCC notes that 32-byte packs pass differently with and without AVX; they never leave the file.)
set(MVPOSE_KERNEL_SOURCES ${PROJECT_SOURCE_DIR}/lib/geometry/dlt_sii_kernel.cpp
                          ${PROJECT_SOURCE_DIR}/lib/geometry/dlt_sii_kernel_avx2.cpp
                          ${PROJECT_SOURCE_DIR}/lib/geometry/dlt_sii_kernel_avx512.cpp)
set_source_files_properties(${MVPOSE_KERNEL_SOURCES} PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-ffp-contract=off;-Wno-psabi" SKIP_PRECOMPILE_HEADERS ON)
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-mavx2 MVPOSE_COMPILER_HAS_AVX2)
# AVX-512 as every CPU with it but the Xeon Phi has it: VL gives the 256-bit operations of the
# transposing loads 32 registers as well (3-5% off the kernel's time here), DQ and BW the masks.
set(MVPOSE_AVX512_FLAGS -mavx512f -mavx512vl -mavx512dq -mavx512bw)
check_cxx_compiler_flag("${MVPOSE_AVX512_FLAGS}" MVPOSE_COMPILER_HAS_AVX512)
if(MVPOSE_COMPILER_HAS_AVX2 AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  set_property(SOURCE ${MVPOSE_KERNEL_SOURCES} APPEND PROPERTY
    COMPILE_DEFINITIONS MVPOSE_KERNEL_AVX2)
  set_property(SOURCE ${PROJECT_SOURCE_DIR}/lib/geometry/dlt_sii_kernel_avx2.cpp APPEND PROPERTY
    COMPILE_OPTIONS -mavx2)
  # AVX-512 halves the instructions of a pack: registers of 16 floats, and 32 of them, so fewer
  # spills.
  if(MVPOSE_COMPILER_HAS_AVX512)
    set_property(SOURCE ${MVPOSE_KERNEL_SOURCES} APPEND PROPERTY
      COMPILE_DEFINITIONS MVPOSE_KERNEL_AVX512)
    set_property(SOURCE ${PROJECT_SOURCE_DIR}/lib/geometry/dlt_sii_kernel_avx512.cpp APPEND
      PROPERTY COMPILE_OPTIONS ${MVPOSE_AVX512_FLAGS})
  endif()
endif()
# The calibration importers include no LibTorch either: they compile faster without its header.
set_source_files_properties(${PROJECT_SOURCE_DIR}/lib/data/rig_import.cpp PROPERTIES
  SKIP_PRECOMPILE_HEADERS ON)
target_link_libraries(mvpose_data PRIVATE tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)
# Data-parallel training (lib/train/distributed.cpp) uses c10d's Gloo process group, whose header
# needs Gloo's (Debian's libgloo-dev); LibTorch itself carries the implementation. Without them
# mvpose builds, and --nproc says data-parallel training is not available.
find_path(MVPOSE_GLOO_INCLUDE_DIR gloo/config.h PATHS ${TORCH_INCLUDE_DIRS})
if(MVPOSE_GLOO_INCLUDE_DIR)
  # The define changes what the c10d header declares: this source skips the precompiled header.
  set_source_files_properties(${PROJECT_SOURCE_DIR}/lib/train/distributed.cpp PROPERTIES
    COMPILE_DEFINITIONS USE_C10D_GLOO SKIP_PRECOMPILE_HEADERS ON)
  target_include_directories(mvpose_train SYSTEM PRIVATE ${MVPOSE_GLOO_INCLUDE_DIR})
else()
  message(WARNING "gloo/config.h not found (Debian: libgloo-dev): building without "
                  "data-parallel training")
endif()
target_include_directories(mvpose_core PUBLIC ${PROJECT_SOURCE_DIR}/lib)
# LibTorch's headers are not ours: include them as system headers so -Wextra speaks only of our code.
target_include_directories(mvpose_core SYSTEM PUBLIC ${TORCH_INCLUDE_DIRS})
target_link_libraries(mvpose_core PUBLIC
  ${TORCH_LIBRARIES} Eigen3::Eigen ${OpenCV_LIBS} JPEG::JPEG yaml-cpp spdlog::spdlog
  Threads::Threads)
if(OpenMP_CXX_FOUND)
  target_link_libraries(mvpose_core PUBLIC OpenMP::OpenMP_CXX)
endif()
target_compile_definitions(mvpose_core PUBLIC MVPOSE_VERSION="${PROJECT_VERSION}"
  MVPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The whole library, for the CLI, the tests and the fuzz targets.
add_library(mvpose INTERFACE)
foreach(layer IN LISTS MVPOSE_LAYERS)
  target_link_libraries(mvpose INTERFACE mvpose_${layer})
endforeach()

file(GLOB_RECURSE MVPOSE_APP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/*.cpp)
add_executable(mvpose_cli ${MVPOSE_APP_SOURCES})
set_target_properties(mvpose_cli PROPERTIES OUTPUT_NAME mvpose RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_link_libraries(mvpose_cli PRIVATE mvpose CLI11::CLI11)
target_compile_options(mvpose_cli PRIVATE ${MVPOSE_WARNINGS})
target_precompile_headers(mvpose_cli REUSE_FROM mvpose_core)

if(MVPOSE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB_RECURSE MVPOSE_TEST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/*.cpp)
  add_executable(mvpose_tests ${MVPOSE_TEST_SOURCES})
  target_link_libraries(mvpose_tests PRIVATE mvpose GTest::gtest GTest::gtest_main
    nlohmann_json::nlohmann_json)
  target_compile_options(mvpose_tests PRIVATE ${MVPOSE_WARNINGS})
  target_precompile_headers(mvpose_tests REUSE_FROM mvpose_core)
  # Tests that run the CLI or the Python scripts find them through these.
  target_compile_definitions(mvpose_tests PRIVATE
    MVPOSE_CLI_PATH="$<TARGET_FILE:mvpose_cli>"
    MVPOSE_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  add_dependencies(mvpose_tests mvpose_cli)
  gtest_discover_tests(mvpose_tests DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
  # The sources as clang-format lays them out (skipped without clang-format-14).
  add_test(NAME FormatCheck COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_format.sh)
  set_tests_properties(FormatCheck PROPERTIES SKIP_RETURN_CODE 77)
endif()

if(MVPOSE_FUZZ)
  # The parsers and their seeds (shared with the deterministic mutation test), compiled once.
  add_library(mvpose_parser_inputs STATIC ${PROJECT_SOURCE_DIR}/tests/fuzzing/parser_inputs.cpp)
  target_link_libraries(mvpose_parser_inputs PUBLIC mvpose)
  target_compile_options(mvpose_parser_inputs PRIVATE ${MVPOSE_WARNINGS})
  target_precompile_headers(mvpose_parser_inputs REUSE_FROM mvpose_core)
  # One target per parser: the names of tests/fuzzing/parser_inputs.cpp.
  set(MVPOSE_FUZZ_PARSERS rig_yaml observation_csv config_yaml npy checkpoint export eval_json bvh
      asf amc totalcapture_calibration totalcapture_ground_truth jpeg)
  foreach(parser IN LISTS MVPOSE_FUZZ_PARSERS)
    add_executable(mvpose_fuzz_${parser} ${PROJECT_SOURCE_DIR}/fuzz/fuzz_parser.cpp)
    target_compile_definitions(mvpose_fuzz_${parser} PRIVATE MVPOSE_FUZZ_PARSER="${parser}")
    target_link_libraries(mvpose_fuzz_${parser} PRIVATE mvpose_parser_inputs)
    target_link_options(mvpose_fuzz_${parser} PRIVATE -fsanitize=fuzzer)
    set_target_properties(mvpose_fuzz_${parser} PROPERTIES
      RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  endforeach()
endif()
