# Top-level build used by `pip install .` (scikit-build-core): builds the plant FMU from
# fmu/ and installs it into the Python package. fmu/ also builds on its own with CMake.
cmake_minimum_required(VERSION 3.16)
project(pendhil LANGUAGES C)
