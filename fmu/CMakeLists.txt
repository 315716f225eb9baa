# PneumaticPendulum.fmu (FMI 2.0, Model Exchange + Co-Simulation) from the C sources here.
#
#   cmake -S fmu -B build/fmu -DCMAKE_BUILD_TYPE=Release
#   cmake --build build/fmu            # -> build/fmu/PneumaticPendulum.fmu
#
# Also used by the top-level CMakeLists.txt (pip install .), which installs the FMU into
# the Python package.  PENDHIL_FMU_BENCH=ON adds the C benchmark driver fmu_bench.
cmake_minimum_required(VERSION 3.16)
project(PneumaticPendulum LANGUAGES C)

option(PENDHIL_FMU_BENCH "build the C doStep benchmark driver (fmu_bench)" OFF)

set(MODEL_IDENTIFIER PneumaticPendulum)
set(FMU_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/model.c ${CMAKE_CURRENT_SOURCE_DIR}/src/solver.c
                ${CMAKE_CURRENT_SOURCE_DIR}/src/fmi2.c)
set(FMU_HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/src/model.h
                ${CMAKE_CURRENT_SOURCE_DIR}/include/fmi2Functions.h
                ${CMAKE_CURRENT_SOURCE_DIR}/include/fmi2FunctionTypes.h
                ${CMAKE_CURRENT_SOURCE_DIR}/include/fmi2TypesPlatform.h)

# FMI 2.0 platform directory name
if(WIN32)
  set(FMI_PLATFORM win)
elseif(APPLE)
  set(FMI_PLATFORM darwin)
else()
  set(FMI_PLATFORM linux)
endif()
if(CMAKE_SIZEOF_VOID_P EQUAL 8)
  string(APPEND FMI_PLATFORM 64)
else()
  string(APPEND FMI_PLATFORM 32)
endif()

set(FMU_STAGING ${CMAKE_CURRENT_BINARY_DIR}/fmu-staging)
set(FMU_FILE ${CMAKE_CURRENT_BINARY_DIR}/${MODEL_IDENTIFIER}.fmu)
get_directory_property(_has_parent PARENT_DIRECTORY)
if(_has_parent)
  set(PENDHIL_FMU_FILE ${FMU_FILE} PARENT_SCOPE)
endif()

add_library(${MODEL_IDENTIFIER} SHARED ${FMU_SOURCES} ${FMU_HEADERS})
target_include_directories(${MODEL_IDENTIFIER} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include
                                                       ${CMAKE_CURRENT_SOURCE_DIR}/src)
set_target_properties(${MODEL_IDENTIFIER} PROPERTIES
  PREFIX ""
  C_STANDARD 99
  C_STANDARD_REQUIRED ON
  C_VISIBILITY_PRESET hidden
  LIBRARY_OUTPUT_DIRECTORY ${FMU_STAGING}/binaries/${FMI_PLATFORM}
  RUNTIME_OUTPUT_DIRECTORY ${FMU_STAGING}/binaries/${FMI_PLATFORM})
foreach(cfg Debug Release RelWithDebInfo MinSizeRel)
  string(TOUPPER ${cfg} CFG)
  set_target_properties(${MODEL_IDENTIFIER} PROPERTIES
    LIBRARY_OUTPUT_DIRECTORY_${CFG} ${FMU_STAGING}/binaries/${FMI_PLATFORM}
    RUNTIME_OUTPUT_DIRECTORY_${CFG} ${FMU_STAGING}/binaries/${FMI_PLATFORM})
endforeach()
if(MSVC)
  target_compile_options(${MODEL_IDENTIFIER} PRIVATE /W4 /WX)
  target_compile_definitions(${MODEL_IDENTIFIER} PRIVATE _CRT_SECURE_NO_WARNINGS)
else()
  target_compile_options(${MODEL_IDENTIFIER} PRIVATE -Wall -Wextra -Werror)
  target_link_libraries(${MODEL_IDENTIFIER} PRIVATE m)
endif()

# Stage modelDescription.xml and the sources, then zip the .fmu (rebuilt when any changes).
add_custom_command(OUTPUT ${FMU_FILE}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${FMU_STAGING}/sources ${FMU_STAGING}/documentation
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/modelDescription.xml
          ${FMU_STAGING}/modelDescription.xml
  COMMAND ${CMAKE_COMMAND} -E copy ${FMU_SOURCES} ${FMU_HEADERS} ${FMU_STAGING}/sources/
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/README.md
          ${FMU_STAGING}/documentation/README.md
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/doc/index.html
          ${FMU_STAGING}/documentation/index.html
  COMMAND ${CMAKE_COMMAND} -E remove -f ${FMU_FILE}
  COMMAND ${CMAKE_COMMAND} -E tar cf ${FMU_FILE} --format=zip
          modelDescription.xml binaries sources documentation
  WORKING_DIRECTORY ${FMU_STAGING}
  DEPENDS ${MODEL_IDENTIFIER} ${CMAKE_CURRENT_SOURCE_DIR}/modelDescription.xml
          ${CMAKE_CURRENT_SOURCE_DIR}/README.md ${CMAKE_CURRENT_SOURCE_DIR}/doc/index.html
          ${FMU_SOURCES} ${FMU_HEADERS}
  COMMENT "Packing ${MODEL_IDENTIFIER}.fmu"
  VERBATIM)
add_custom_target(${MODEL_IDENTIFIER}_fmu ALL DEPENDS ${FMU_FILE})

if(PENDHIL_FMU_BENCH AND NOT WIN32)
  add_executable(fmu_bench ${CMAKE_CURRENT_SOURCE_DIR}/bench/fmu_bench.c)
  target_include_directories(fmu_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_compile_options(fmu_bench PRIVATE -Wall -Wextra -Werror)
  set_target_properties(fmu_bench PROPERTIES C_STANDARD 99)
  target_compile_definitions(fmu_bench PRIVATE _POSIX_C_SOURCE=200809L)
  target_link_libraries(fmu_bench PRIVATE ${CMAKE_DL_LIBS} m)
  add_dependencies(fmu_bench ${MODEL_IDENTIFIER})
endif()
