# Top-level build used by `pip install .` (scikit-build-core): builds the FMUs from fmu/
# (and the native closed loop from native/, see the end of this file)
# and installs them into the Python package as pendhil/_fmu/PneumaticPendulum.fmu and
# pendhil/_fmu/StatePIController.fmu,
# together with a copy of the FMU's sources (pendhil/_fmu/source) so that
# `pendhil fmu build` can rebuild it from an installed package. fmu/ also builds on its
# own with plain CMake (see fmu/README.md).
cmake_minimum_required(VERSION 3.16)
project(pendhil LANGUAGES C)

add_subdirectory(fmu)

install(FILES ${PENDHIL_FMU_FILE} ${PENDHIL_CONTROLLER_FMU_FILE} ${PENDHIL_DISTURBANCE_FMU_FILE}
        DESTINATION pendhil/_fmu)
install(FILES ${PENDHIL_FMU3_FILE} ${PENDHIL_CONTROLLER_FMU3_FILE}
        ${PENDHIL_DISTURBANCE_FMU3_FILE} DESTINATION pendhil/_fmu/fmi3)
install(FILES fmu/CMakeLists.txt fmu/README.md DESTINATION pendhil/_fmu/source)
install(DIRECTORY fmu/src fmu/include fmu/bench fmu/doc fmu/fmi3 fmu/PneumaticPendulum
        DESTINATION pendhil/_fmu/source)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fmu/StatePIController/model.c)
  install(DIRECTORY fmu/StatePIController DESTINATION pendhil/_fmu/source)
endif()

# The native closed loop (native/, libpendhil_loop) beside the FMUs: pendhil/_native/,
# with its sources so an installed package can rebuild it (pendhil.cosim.native).
add_subdirectory(native)
install(TARGETS pendhil_loop LIBRARY DESTINATION pendhil/_native RUNTIME DESTINATION pendhil/_native)
install(FILES native/CMakeLists.txt native/loop.c native/loop.h DESTINATION pendhil/_native/source)
