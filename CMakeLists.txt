cmake_minimum_required(VERSION 3.16)
project(trms C)

# Two libraries from one set of sources:
#   trms       the FMU binary (binaries/linux64/trms.so), FMI 2.0 functions exported, nothing else
#   trms_core  the physics core and solvers, loaded by the Python harness through cffi
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(TRMS_SANITIZE "Build with -fsanitize=address,undefined,float-cast-overflow" OFF)

# The FMU's sources; modelDescription.xml lists the same files in <SourceFiles> (tested).
set(TRMS_MODEL_SOURCES
  c_src/trms_vars.c
  c_src/trms_core.c
  c_src/trms_solver.c
  c_src/trms_model.c
  c_src/trms_jacobian.c
  c_src/trms_resources.c)

set(TRMS_WARNINGS -Wall -Wextra -Wpedantic -Werror -Wshadow -Wconversion -Wno-sign-conversion)

function(trms_library target)
  add_library(${target} SHARED ${ARGN})
  target_include_directories(${target} PRIVATE c_src c_src/fmi2)
  target_compile_options(${target} PRIVATE ${TRMS_WARNINGS} -fno-fast-math)
  target_link_libraries(${target} PRIVATE m)
  set_target_properties(${target} PROPERTIES C_VISIBILITY_PRESET hidden)
  target_link_options(${target} PRIVATE -Wl,--no-undefined -Wl,--as-needed)
  if(TRMS_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer -fno-sanitize-recover=all)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined,float-cast-overflow)
    # sanitizer runtimes are loaded by LD_PRELOAD in the host process
    target_link_options(${target} PRIVATE -Wl,--allow-shlib-undefined)
  endif()
endfunction()

trms_library(trms ${TRMS_MODEL_SOURCES} c_src/fmi2Functions.c)
set_target_properties(trms PROPERTIES PREFIX "" OUTPUT_NAME trms)

trms_library(trms_core ${TRMS_MODEL_SOURCES} c_src/trms_sim.c)
# cffi looks the core's functions up by name
set_target_properties(trms_core PROPERTIES C_VISIBILITY_PRESET default)
