# The compiled core, tdetsm_cli._core (tdetsm_cli/core), built by scikit-build-core at install.
# Pinocchio is used from its headers only (ABA, CRBA, non-linear effects on the core's own
# joint collection); they come from the pin wheel in the build environment, Eigen's from
# cmeel-eigen, Boost's from cmeel-boost (a dependency of pin).  Nothing is linked from them.
cmake_minimum_required(VERSION 3.18)
project(tdetsm_core LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# -O2 and no -march: the same instructions on every x86-64 machine (C++ and the law's C99).  -ffp-contract=off: no
# fused multiply-add, so the numbers are the same bit for bit wherever the wheel runs.
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")
set(CMAKE_C_FLAGS_RELEASE "-O2 -DNDEBUG")
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
add_compile_options(-ffp-contract=off)

find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)

# the cmeel prefix of the pin wheel: <site-packages>/cmeel.prefix/include holds Pinocchio's,
# Eigen's (include/eigen3) and Boost's headers
execute_process(
  COMMAND "${Python_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/tools/cmeel_include.py"
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE CMEEL_INCLUDE RESULT_VARIABLE found)
if(NOT found EQUAL 0 OR NOT EXISTS "${CMEEL_INCLUDE}/pinocchio/algorithm/aba.hpp")
  message(FATAL_ERROR "Pinocchio's headers were not found (pip install pin cmeel-eigen): "
                      "${CMEEL_INCLUDE}")
endif()
message(STATUS "Pinocchio, Eigen and Boost headers: ${CMEEL_INCLUDE}")

nanobind_add_module(_core NB_STATIC NOMINSIZE  # NOMINSIZE: -O2, not nanobind's default -Os
  tdetsm_cli/core/bindings.cpp
  tdetsm_cli/core/plant.cpp
  tdetsm_cli/core/law/td_law.c)  # the law `tdetsm export` writes out: the same file
target_include_directories(_core SYSTEM PRIVATE "${CMEEL_INCLUDE}" "${CMEEL_INCLUDE}/eigen3")
# the compile definitions Pinocchio's CMake config exports
target_compile_definitions(_core PRIVATE
  BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30
  BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS BOOST_FUSION_INVOKE_MAX_ARITY=12)
install(TARGETS _core LIBRARY DESTINATION tdetsm_cli)
# the shipped robots and scenarios travel inside the package (paths.py looks there first)
install(DIRECTORY urdf/ DESTINATION tdetsm_cli/data/urdf)
install(DIRECTORY scenarios/ DESTINATION tdetsm_cli/data/scenarios)
install(DIRECTORY docs/examples/ DESTINATION tdetsm_cli/data/examples)  # tdetsm examples
