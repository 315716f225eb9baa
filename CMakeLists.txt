# Top-level build used by `pip install .` (scikit-build-core): builds the plant FMU from
# fmu/ and installs it into the Python package as pendhil/_fmu/PneumaticPendulum.fmu,
# together with a copy of the FMU's sources (pendhil/_fmu/source) so that
# `pendhil fmu build` can rebuild it from an installed package. fmu/ also builds on its
# own with plain CMake (see fmu/README.md).
cmake_minimum_required(VERSION 3.16)
project(pendhil LANGUAGES C)

add_subdirectory(fmu)

install(FILES ${PENDHIL_FMU_FILE} DESTINATION pendhil/_fmu)
install(FILES fmu/CMakeLists.txt fmu/modelDescription.xml fmu/README.md
        DESTINATION pendhil/_fmu/source)
install(DIRECTORY fmu/src fmu/include fmu/bench fmu/doc DESTINATION pendhil/_fmu/source)
