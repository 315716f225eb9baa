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
# the whole fmu/ tree as the installed FMUs' source copy (their build key hashes it, and
# the resolver rebuilds from it): every model folder, whatever its name, without build
# output — the same files pendhil.fmu's key reads (_SKIP_DIRS, _SKIP_SUFFIXES)
install(DIRECTORY fmu/ DESTINATION pendhil/_fmu/source
        REGEX "/(build|cmake-build|__pycache__|\\.)[^/]*/" EXCLUDE
        REGEX "/\\.[^/]*$" EXCLUDE
        REGEX "\\.(fmu|o|obj|so|dll|dylib|a|zip|pyc|key|tmp)$" EXCLUDE)

# The native closed loop (native/, libpendhil_loop) beside the FMUs: pendhil/_native/,
# with its sources so an installed package can rebuild it (pendhil.cosim.native).
add_subdirectory(native)
install(TARGETS pendhil_loop LIBRARY DESTINATION pendhil/_native RUNTIME DESTINATION pendhil/_native)
install(FILES native/CMakeLists.txt native/loop.c native/loop.h native/floor.c
              native/chunkwriter.c native/chunkwriter.h
        DESTINATION pendhil/_native/source)
