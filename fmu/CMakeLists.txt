# The FMI 2.0 FMUs of pendhil from the C sources here, built the way the Modelica
# Reference-FMUs are: one generic FMI glue (src/, include/) and one directory per model
# (config.h, model files, modelDescription.xml).
#
#   PneumaticPendulum.fmu   the plant (Model Exchange + Co-Simulation)
#   StatePIController.fmu   the discrete state-PI block (Co-Simulation)
#   DisturbanceSchedule.fmu a scenario's disturbance pulses as outputs (Co-Simulation)
#
#   cmake -S fmu -B build/fmu -DCMAKE_BUILD_TYPE=Release
#   cmake --build build/fmu            # -> build/fmu/PneumaticPendulum.fmu, StatePIController.fmu
#
# Also used by the top-level CMakeLists.txt (pip install .), which installs the FMUs into
# the Python package.  PENDHIL_FMU_BENCH=ON adds the C benchmark driver fmu_bench.
cmake_minimum_required(VERSION 3.16)
project(PendhilFMUs LANGUAGES C)

option(PENDHIL_FMU_BENCH "build the C doStep benchmark driver (fmu_bench)" OFF)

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

set(FMI_GLUE ${CMAKE_CURRENT_SOURCE_DIR}/src/fmi2.c ${CMAKE_CURRENT_SOURCE_DIR}/src/fmi2_modes.c
             ${CMAKE_CURRENT_SOURCE_DIR}/src/fmi2_state.c)
set(FMI_GLUE_HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/src/fmu_model.h
                     ${CMAKE_CURRENT_SOURCE_DIR}/src/fmu_resources.h
                     ${CMAKE_CURRENT_SOURCE_DIR}/src/fmu_snapshot.h
                     ${CMAKE_CURRENT_SOURCE_DIR}/src/fmi2_instance.h
                     ${CMAKE_CURRENT_SOURCE_DIR}/include/fmi2Functions.h
                     ${CMAKE_CURRENT_SOURCE_DIR}/include/fmi2FunctionTypes.h
                     ${CMAKE_CURRENT_SOURCE_DIR}/include/fmi2TypesPlatform.h)

# Every FMU ships resources/start_values.txt (src/fmu_resources.h): the built ones with no
# entries (their compiled defaults are the XML's start values), exports with their values.
set(START_VALUES_TEMPLATE ${CMAKE_CURRENT_BINARY_DIR}/start_values.txt)
file(WRITE ${START_VALUES_TEMPLATE}
     "# start values that differ from the compiled defaults (none: the XML's start values)\n"
     "# one per line: R|I|B <valueReference> <value> [name] (see sources/fmu_resources.h)\n")

# add_fmu(<ModelIdentifier> SOURCES <model .c files> [HEADERS ...] [DOCS ...]) — the one
#   function per FMU, at the end of this file: both FMI versions from the same model files
#   (fmu2_package, then fmu3_package, which reads the GUID header the first one wrote).
#
# fmu2_package: builds <ModelIdentifier>.fmu from fmu/<ModelIdentifier>/ and the glue; the
#   GUID is read from that directory's modelDescription.xml (its only written copy) into
#   fmu_guid.h. Sets <ModelIdentifier>_FMU_FILE in the caller's scope.
# The shared library of one FMU (FMI 2.0 or 3.0 glue alike): target, its file name (the
# model identifier), the model's folder, the generated-header folder, the binaries folder
# of the staged FMU, then the sources and headers.
function(fmu_library target output model_dir gen_dir bin_dir)
  add_library(${target} SHARED ${ARGN})
  target_include_directories(${target} PRIVATE ${model_dir} ${gen_dir}
                             ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR}/include)
  set_target_properties(${target} PROPERTIES
    OUTPUT_NAME ${output}
    PREFIX ""
    C_STANDARD 99
    C_STANDARD_REQUIRED ON
    C_VISIBILITY_PRESET hidden
    LIBRARY_OUTPUT_DIRECTORY ${bin_dir}
    RUNTIME_OUTPUT_DIRECTORY ${bin_dir})
  foreach(cfg Debug Release RelWithDebInfo MinSizeRel)
    string(TOUPPER ${cfg} CFG)
    set_target_properties(${target} PROPERTIES
      LIBRARY_OUTPUT_DIRECTORY_${CFG} ${bin_dir}
      RUNTIME_OUTPUT_DIRECTORY_${CFG} ${bin_dir})
  endforeach()
  if(MSVC)
    target_compile_options(${target} PRIVATE /W4 /WX /fp:precise)
    target_compile_definitions(${target} PRIVATE _CRT_SECURE_NO_WARNINGS)
  else()
    # -ffp-contract=off: no fused multiply-add, so a*b + c rounds twice as in Python
    # (the controller is bit-identical to pendhil.control.StatePI only without FMA).
    target_compile_options(${target} PRIVATE -Wall -Wextra -Werror -ffp-contract=off)
    target_link_libraries(${target} PRIVATE m)
  endif()
  target_link_libraries(${target} PRIVATE ${CMAKE_DL_LIBS}) # dladdr: resources beside the library
endfunction()

function(fmu2_package name)
  cmake_parse_arguments(ARG "" "" "SOURCES;HEADERS;DOCS" ${ARGN})
  set(dir ${CMAKE_CURRENT_SOURCE_DIR}/${name})
  set(gen ${CMAKE_CURRENT_BINARY_DIR}/${name}-generated)
  set(staging ${CMAKE_CURRENT_BINARY_DIR}/${name}-staging)
  set(fmu_file ${CMAKE_CURRENT_BINARY_DIR}/${name}.fmu)

  file(READ ${dir}/modelDescription.xml md)
  string(REGEX MATCH "guid=\"(\\{[0-9a-fA-F-]+\\})\"" _ "${md}")
  if(NOT CMAKE_MATCH_1)
    message(FATAL_ERROR "${dir}/modelDescription.xml has no guid=\"{...}\"")
  endif()
  file(WRITE ${gen}/fmu_guid.h.in
       "/* generated by fmu/CMakeLists.txt from modelDescription.xml: do not edit */\n"
       "#define MODEL_GUID \"${CMAKE_MATCH_1}\"\n")
  configure_file(${gen}/fmu_guid.h.in ${gen}/fmu_guid.h COPYONLY)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${dir}/modelDescription.xml)

  set(srcs ${ARG_SOURCES} ${FMI_GLUE})
  set(hdrs ${dir}/config.h ${ARG_HEADERS} ${FMI_GLUE_HEADERS} ${gen}/fmu_guid.h)
  fmu_library(${name} ${name} ${dir} ${gen} ${staging}/binaries/${FMI_PLATFORM}
              ${srcs} ${hdrs})

  set(docs_copy)
  foreach(doc ${ARG_DOCS})
    list(APPEND docs_copy COMMAND ${CMAKE_COMMAND} -E copy ${doc} ${staging}/documentation/)
  endforeach()
  # Stage modelDescription.xml and the sources (flat: the includes name files only),
  # then zip the .fmu (rebuilt when any changes).
  add_custom_command(OUTPUT ${fmu_file}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${staging}/sources ${staging}/documentation
            ${staging}/resources
    COMMAND ${CMAKE_COMMAND} -E copy ${START_VALUES_TEMPLATE} ${staging}/resources/
    COMMAND ${CMAKE_COMMAND} -E copy ${dir}/modelDescription.xml ${staging}/modelDescription.xml
    COMMAND ${CMAKE_COMMAND} -E copy ${srcs} ${hdrs} ${staging}/sources/
    ${docs_copy}
    COMMAND ${CMAKE_COMMAND} -E remove -f ${fmu_file}
    COMMAND ${CMAKE_COMMAND} -E tar cf ${fmu_file} --format=zip
            modelDescription.xml binaries sources documentation resources
    WORKING_DIRECTORY ${staging}
    DEPENDS ${name} ${dir}/modelDescription.xml ${srcs} ${hdrs} ${ARG_DOCS}
            ${START_VALUES_TEMPLATE}
    COMMENT "Packing ${name}.fmu"
    VERBATIM)
  add_custom_target(${name}_fmu ALL DEPENDS ${fmu_file})
  set(${name}_FMU_FILE ${fmu_file} PARENT_SCOPE)
endfunction()

# FMI 3.0 platform tuple (binaries/<arch>-<os>)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  set(FMI3_ARCH aarch64)
elseif(CMAKE_SIZEOF_VOID_P EQUAL 8)
  set(FMI3_ARCH x86_64)
else()
  set(FMI3_ARCH x86)
endif()
if(WIN32)
  set(FMI3_PLATFORM ${FMI3_ARCH}-windows)
elseif(APPLE)
  set(FMI3_PLATFORM ${FMI3_ARCH}-darwin)
else()
  set(FMI3_PLATFORM ${FMI3_ARCH}-linux)
endif()
set(FMI3_GLUE ${CMAKE_CURRENT_SOURCE_DIR}/src/fmi3.c ${CMAKE_CURRENT_SOURCE_DIR}/src/fmi3_modes.c
              ${CMAKE_CURRENT_SOURCE_DIR}/src/fmi3_values.c)
set(FMI3_GLUE_HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/src/fmu_model.h
                      ${CMAKE_CURRENT_SOURCE_DIR}/src/fmu_resources.h
                      ${CMAKE_CURRENT_SOURCE_DIR}/src/fmu_snapshot.h
                      ${CMAKE_CURRENT_SOURCE_DIR}/src/fmi3_instance.h
                      ${CMAKE_CURRENT_SOURCE_DIR}/include/fmi3Functions.h
                      ${CMAKE_CURRENT_SOURCE_DIR}/include/fmi3FunctionTypes.h
                      ${CMAKE_CURRENT_SOURCE_DIR}/include/fmi3PlatformTypes.h)

# fmu3_package(<ModelIdentifier> SOURCES ... [HEADERS ...] [DOCS ...]), after fmu2_package:
#   the FMI 3.0 twin, fmi3/<ModelIdentifier>.fmu, from the same model files with the FMI 3.0
#   glue, modelDescription3.xml (as modelDescription.xml) and sources/buildDescription.xml
#   (both written by fmi3/description.py from the FMI 2.0 description).
function(fmu3_package name)
  cmake_parse_arguments(ARG "" "" "SOURCES;HEADERS;DOCS" ${ARGN})
  set(dir ${CMAKE_CURRENT_SOURCE_DIR}/${name})
  set(gen ${CMAKE_CURRENT_BINARY_DIR}/${name}-generated)
  set(staging ${CMAKE_CURRENT_BINARY_DIR}/${name}-fmi3-staging)
  set(fmu_file ${CMAKE_CURRENT_BINARY_DIR}/fmi3/${name}.fmu)
  set(target ${name}_fmi3)
  set(srcs ${ARG_SOURCES} ${FMI3_GLUE})
  set(hdrs ${dir}/config.h ${ARG_HEADERS} ${FMI3_GLUE_HEADERS} ${gen}/fmu_guid.h)
  fmu_library(${target} ${name} ${dir} ${gen} ${staging}/binaries/${FMI3_PLATFORM}
              ${srcs} ${hdrs})
  set(docs_copy)
  foreach(doc ${ARG_DOCS})
    list(APPEND docs_copy COMMAND ${CMAKE_COMMAND} -E copy ${doc} ${staging}/documentation/)
  endforeach()
  add_custom_command(OUTPUT ${fmu_file}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${staging}/sources ${staging}/documentation
            ${staging}/resources ${CMAKE_CURRENT_BINARY_DIR}/fmi3
    COMMAND ${CMAKE_COMMAND} -E copy ${START_VALUES_TEMPLATE} ${staging}/resources/
    COMMAND ${CMAKE_COMMAND} -E copy ${dir}/modelDescription3.xml ${staging}/modelDescription.xml
    COMMAND ${CMAKE_COMMAND} -E copy ${srcs} ${hdrs} ${dir}/buildDescription.xml
            ${staging}/sources/
    ${docs_copy}
    COMMAND ${CMAKE_COMMAND} -E remove -f ${fmu_file}
    COMMAND ${CMAKE_COMMAND} -E tar cf ${fmu_file} --format=zip
            modelDescription.xml binaries sources documentation resources
    WORKING_DIRECTORY ${staging}
    DEPENDS ${target} ${dir}/modelDescription3.xml ${dir}/buildDescription.xml ${srcs} ${hdrs}
            ${ARG_DOCS} ${START_VALUES_TEMPLATE}
    COMMENT "Packing fmi3/${name}.fmu"
    VERBATIM)
  add_custom_target(${target}_fmu ALL DEPENDS ${fmu_file})
  set(${name}_FMU3_FILE ${fmu_file} PARENT_SCOPE)
endfunction()

# the one function per FMU: FMI 2.0 and FMI 3.0 from one list of model files.
# Sets <ModelIdentifier>_FMU_FILE and <ModelIdentifier>_FMU3_FILE.
function(add_fmu name)
  fmu2_package(${name} ${ARGN})
  fmu3_package(${name} ${ARGN})
  set(${name}_FMU_FILE ${${name}_FMU_FILE} PARENT_SCOPE)
  set(${name}_FMU3_FILE ${${name}_FMU3_FILE} PARENT_SCOPE)
endfunction()

add_fmu(PneumaticPendulum
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/PneumaticPendulum/model.c
          ${CMAKE_CURRENT_SOURCE_DIR}/PneumaticPendulum/check.c
          ${CMAKE_CURRENT_SOURCE_DIR}/PneumaticPendulum/solver.c
          ${CMAKE_CURRENT_SOURCE_DIR}/PneumaticPendulum/variables.c
  HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/PneumaticPendulum/model.h
  DOCS ${CMAKE_CURRENT_SOURCE_DIR}/README.md ${CMAKE_CURRENT_SOURCE_DIR}/doc/index.html)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/StatePIController/model.c)
  add_fmu(StatePIController
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/StatePIController/model.c
            ${CMAKE_CURRENT_SOURCE_DIR}/StatePIController/estimator.c
    HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/StatePIController/estimator.h
    DOCS ${CMAKE_CURRENT_SOURCE_DIR}/StatePIController/README.md
         ${CMAKE_CURRENT_SOURCE_DIR}/StatePIController/index.html)
endif()

add_fmu(DisturbanceSchedule
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/DisturbanceSchedule/model.c
  DOCS ${CMAKE_CURRENT_SOURCE_DIR}/README.md)

get_directory_property(_has_parent PARENT_DIRECTORY)
if(_has_parent)
  set(PENDHIL_FMU_FILE ${PneumaticPendulum_FMU_FILE} PARENT_SCOPE)
  set(PENDHIL_CONTROLLER_FMU_FILE ${StatePIController_FMU_FILE} PARENT_SCOPE)
  set(PENDHIL_FMU3_FILE ${PneumaticPendulum_FMU3_FILE} PARENT_SCOPE)
  set(PENDHIL_CONTROLLER_FMU3_FILE ${StatePIController_FMU3_FILE} PARENT_SCOPE)
  set(PENDHIL_DISTURBANCE_FMU_FILE ${DisturbanceSchedule_FMU_FILE} PARENT_SCOPE)
  set(PENDHIL_DISTURBANCE_FMU3_FILE ${DisturbanceSchedule_FMU3_FILE} PARENT_SCOPE)
endif()

if(PENDHIL_FMU_BENCH AND NOT WIN32)
  add_executable(fmu_bench ${CMAKE_CURRENT_SOURCE_DIR}/bench/fmu_bench.c)
  target_include_directories(fmu_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include
                             ${CMAKE_CURRENT_BINARY_DIR}/PneumaticPendulum-generated)
  target_compile_options(fmu_bench PRIVATE -Wall -Wextra -Werror)
  set_target_properties(fmu_bench PROPERTIES C_STANDARD 99)
  target_compile_definitions(fmu_bench PRIVATE _POSIX_C_SOURCE=200809L)
  target_link_libraries(fmu_bench PRIVATE ${CMAKE_DL_LIBS} m)
  add_dependencies(fmu_bench PneumaticPendulum)
endif()
