# pendhil's native closed loop (libpendhil_loop): virtual-time co-simulation, N periods per
# call, loaded once through ctypes by src/pendhil/cosim/native.py.
#
#   cmake -S native -B build/native -DCMAKE_BUILD_TYPE=Release && cmake --build build/native
#
# Built by the top-level CMakeLists.txt (pip install .) beside the FMUs and installed into
# the package as pendhil/_native/; in a source checkout native.py builds it into the cache.
cmake_minimum_required(VERSION 3.16)
project(PendhilNative LANGUAGES C)

add_library(pendhil_loop SHARED ${CMAKE_CURRENT_SOURCE_DIR}/loop.c ${CMAKE_CURRENT_SOURCE_DIR}/loop.h
            ${CMAKE_CURRENT_SOURCE_DIR}/chunkwriter.c ${CMAKE_CURRENT_SOURCE_DIR}/chunkwriter.h)
set_target_properties(pendhil_loop PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
if(MSVC)
  target_compile_options(pendhil_loop PRIVATE /W4 /fp:precise)
  set_target_properties(pendhil_loop PROPERTIES WINDOWS_EXPORT_ALL_SYMBOLS ON)
else()
  # -ffp-contract=off: no fused multiply-add, so a*b + c rounds twice as in Python
  # (the loop is bit-identical to the Python loop only without FMA).
  target_compile_options(pendhil_loop PRIVATE -Wall -Wextra -Werror -ffp-contract=off
                         -fno-fast-math)
  target_link_libraries(pendhil_loop PRIVATE m)
endif()
# the session recorder's chunk writer thread (chunkwriter.c): pthreads, and dlopen for the
# system's libzstd and libz (loaded at run time: nothing of theirs is needed to build)
find_package(Threads REQUIRED)
target_link_libraries(pendhil_loop PRIVATE Threads::Threads ${CMAKE_DL_LIBS})

option(PENDHIL_FLOOR "build the C floor driver of benchmarks/masters.py (floor)" OFF)
if(PENDHIL_FLOOR AND NOT WIN32)
  add_executable(pendhil_floor ${CMAKE_CURRENT_SOURCE_DIR}/floor.c)
  # the FMI 2.0 headers: fmu/include/ beside native/ in a source checkout; installed,
  # this folder is pendhil/_native/source/ and they are pendhil/_fmu/source/include/
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/../fmu/include/fmi2Functions.h")
    set(PENDHIL_FMI2_INCLUDE "${CMAKE_CURRENT_SOURCE_DIR}/../fmu/include")
  else()
    set(PENDHIL_FMI2_INCLUDE "${CMAKE_CURRENT_SOURCE_DIR}/../../_fmu/source/include")
  endif()
  target_include_directories(pendhil_floor PRIVATE ${PENDHIL_FMI2_INCLUDE})
  target_compile_options(pendhil_floor PRIVATE -Wall -Wextra -Werror -ffp-contract=off)
  set_target_properties(pendhil_floor PROPERTIES C_STANDARD 99)
  target_compile_definitions(pendhil_floor PRIVATE _POSIX_C_SOURCE=200809L)
  target_link_libraries(pendhil_floor PRIVATE ${CMAKE_DL_LIBS} m)
endif()
