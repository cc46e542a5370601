# Included by interface packages built against the ROS 2 Jazzy wheels from PyPI
# (launch_scripts/setup.sh builds composition_interfaces with it; msg/ has the
# same fix inline). Those wheels export CMake targets whose
# INTERFACE_INCLUDE_DIRECTORIES name folders of the machine that built them
# (/opt/python/cp311-cp311/include/python3.11 and that Python's numpy include
# folder). CMake refuses an imported target with a missing include folder, so
# every such missing entry is replaced with this Python's include folder and
# the numpy include folder of the Python we build for. Nothing outside the
# package being built is touched. Include it after the package's find_package
# lines.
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
      message(STATUS "wheel include fix: include folders of ${_target} -> ${_new_dirs}")
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new_dirs}")
    endif()
  endforeach()
endfunction()
