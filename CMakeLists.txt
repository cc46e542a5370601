# The ament package `coalition`: installs the Rust executables (built by cargo),
# the launch files of launch_scripts/, the parameter file and the RViz
# configuration into share/coalition and lib/coalition, so that `ros2 pkg list`,
# `ros2 run coalition coalition_node` and `ros2 launch coalition
# coalition.launch.py` find them. The messages are the separate package msg/
# (coalition_msgs).
#
#   COALITION_BIN_DIR      folder with coalition_node and coalition (default:
#                          target/release, built here with cargo when missing)
#   COALITION_LINK_BINARIES  ON: lib/coalition/* are symbolic links to the
#                          cargo build (launch_scripts/setup.sh: a rebuild is
#                          seen at once); OFF (default): copies
cmake_minimum_required(VERSION 3.21)
project(coalition NONE)

find_package(ament_cmake REQUIRED)

set(COALITION_BIN_DIR "${CMAKE_CURRENT_SOURCE_DIR}/target/release" CACHE PATH
  "folder of the cargo-built coalition_node and coalition")
option(COALITION_LINK_BINARIES "install symbolic links to the cargo build instead of copies" OFF)

if(NOT EXISTS "${COALITION_BIN_DIR}/coalition_node")
  find_program(CARGO cargo REQUIRED)
  add_custom_target(cargo_build ALL
    COMMAND ${CARGO} build --release --bins
    WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}"
    COMMENT "cargo build --release --bins")
endif()

foreach(_exe coalition_node coalition)
  if(COALITION_LINK_BINARIES)
    install(CODE "
      file(MAKE_DIRECTORY \"\${CMAKE_INSTALL_PREFIX}/lib/coalition\")
      file(REMOVE \"\${CMAKE_INSTALL_PREFIX}/lib/coalition/${_exe}\")
      file(CREATE_LINK \"${COALITION_BIN_DIR}/${_exe}\"
        \"\${CMAKE_INSTALL_PREFIX}/lib/coalition/${_exe}\" SYMBOLIC)")
  else()
    install(PROGRAMS "${COALITION_BIN_DIR}/${_exe}" DESTINATION lib/coalition)
  endif()
endforeach()

file(GLOB _launch_files CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/launch_scripts/*.launch.py")
install(FILES ${_launch_files} DESTINATION share/coalition/launch)
install(FILES launch_scripts/coalition.rviz DESTINATION share/coalition/rviz)
install(FILES params/coalition_node.yaml DESTINATION share/coalition/params)
# The demo launch file runs the rclpy fleet simulator and request stream of
# the demo (tests/python/demo.py with its harness) beside the node.
install(FILES tests/python/demo.py tests/python/node_launch.py DESTINATION share/coalition/demo)
install(DIRECTORY tests/python/harness DESTINATION share/coalition/demo
  PATTERN "__pycache__" EXCLUDE)

ament_package()
