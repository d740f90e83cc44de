cmake_minimum_required(VERSION 3.15)
project(rcm_kernel LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
# The venv's interpreter (setup.sh passes -DPython3_EXECUTABLE): nanobind and Eigen come from its
# site-packages (nanobind and cmeel-eigen wheels, pinned in requirements/python.txt).
# nanobind wants FindPython's variables (Python_*), ROS and setup.sh speak Python3_*.
if(Python3_EXECUTABLE AND NOT Python_EXECUTABLE)
  set(Python_EXECUTABLE "${Python3_EXECUTABLE}")
endif()
find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])"
  OUTPUT_VARIABLE site_packages OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
find_package(nanobind CONFIG REQUIRED)
find_package(Eigen3 3.4 CONFIG REQUIRED NO_DEFAULT_PATH
  PATHS "${site_packages}/cmeel.prefix/share/eigen3/cmake")

file(GLOB kernel_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
nanobind_add_module(_native NB_STATIC ${kernel_sources})
target_include_directories(_native PRIVATE src)
target_link_libraries(_native PRIVATE Eigen3::Eigen)
# Built and run on the same machine (make setup): the host's vector units.
target_compile_options(_native PRIVATE -O3 -march=native -Wall -Wextra)

ament_python_install_package(rcm_kernel PACKAGE_DIR python/rcm_kernel)
install(TARGETS _native LIBRARY DESTINATION "${PYTHON_INSTALL_DIR}/rcm_kernel")

ament_package()
