cmake_minimum_required(VERSION 3.21)
project(coalition_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# The ROS 2 Jazzy wheels from PyPI export CMake targets whose
# INTERFACE_INCLUDE_DIRECTORIES name folders of the machine that built them
# (/opt/python/cp311-cp311/include/python3.11 and that Python's numpy include
# folder). CMake refuses an imported target with a missing include folder, so
# every such missing entry is replaced with this Python's include folder and
# the numpy include folder of the Python we build for. Nothing outside this
# project is touched.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)

function(coalition_fix_imported_includes)
  get_directory_property(_targets IMPORTED_TARGETS)
  foreach(_target IN LISTS _targets)
    get_target_property(_type ${_target} TYPE)
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_new_dirs "")
    set(_changed FALSE)
    foreach(_dir IN LISTS _dirs)
      # Generator expressions and folders that exist are kept as they are.
      if(_dir MATCHES "^\\$<" OR EXISTS "${_dir}")
        list(APPEND _new_dirs "${_dir}")
      elseif(_dir MATCHES "numpy")
        list(APPEND _new_dirs ${Python3_NumPy_INCLUDE_DIRS})
        set(_changed TRUE)
      elseif(_dir MATCHES "^/opt/python/")
        list(APPEND _new_dirs ${Python3_INCLUDE_DIRS})
        set(_changed TRUE)
      else()
        list(APPEND _new_dirs "${_dir}")
      endif()
    endforeach()
    if(_changed)
      list(REMOVE_DUPLICATES _new_dirs)
      message(STATUS "coalition_msgs: include folders of ${_target} -> ${_new_dirs}")
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new_dirs}")
    endif()
  endforeach()
endfunction()
coalition_fix_imported_includes()

file(GLOB _msg_files RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS "msg/*.msg")
list(SORT _msg_files)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${_msg_files}
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
