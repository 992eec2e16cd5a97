# Finds Debian's ROS1 bag library (librosbag-storage-dev) and the sensor_msgs headers
# (libsensor-msgs-dev) without ROS' own CMake configs, which need catkin/ament tooling.
# Defines RosbagStorage_FOUND and the imported target RosbagStorage::RosbagStorage.
find_path(RosbagStorage_INCLUDE_DIR rosbag/bag.h)
find_path(RosbagStorage_SENSOR_MSGS_DIR sensor_msgs/Image.h)
# Debian installs these ROS 2 helper headers one level deeper than rosbag's includes expect.
set(_rosbag_nested pluginlib class_loader rcpputils rcutils ament_index_cpp)
set(RosbagStorage_NESTED_DIRS "")
foreach(_d ${_rosbag_nested})
  find_path(_dir_${_d} ${_d} PATHS /usr/include/${_d} NO_DEFAULT_PATH)
  if(_dir_${_d})
    list(APPEND RosbagStorage_NESTED_DIRS ${_dir_${_d}})
  endif()
endforeach()
set(_rosbag_libs rosbag_storage roscpp_serialization rostime cpp_common console_bridge)
set(RosbagStorage_LIBRARIES "")
set(_rosbag_missing "")
foreach(_l ${_rosbag_libs})
  find_library(RosbagStorage_LIB_${_l} ${_l})
  if(RosbagStorage_LIB_${_l})
    list(APPEND RosbagStorage_LIBRARIES ${RosbagStorage_LIB_${_l}})
  else()
    list(APPEND _rosbag_missing ${_l})
  endif()
endforeach()
list(LENGTH RosbagStorage_NESTED_DIRS _n_nested)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(RosbagStorage
  REQUIRED_VARS RosbagStorage_INCLUDE_DIR RosbagStorage_SENSOR_MSGS_DIR RosbagStorage_LIB_rosbag_storage
                RosbagStorage_LIB_roscpp_serialization RosbagStorage_LIB_rostime RosbagStorage_LIB_cpp_common
                RosbagStorage_LIB_console_bridge)
if(RosbagStorage_FOUND AND NOT TARGET RosbagStorage::RosbagStorage)
  add_library(RosbagStorage::RosbagStorage INTERFACE IMPORTED)
  # /usr/include itself must not be listed: it breaks the C++ library's #include_next.
  set(RosbagStorage_INCLUDE_DIRS ${RosbagStorage_INCLUDE_DIR} ${RosbagStorage_SENSOR_MSGS_DIR} ${RosbagStorage_NESTED_DIRS})
  list(REMOVE_DUPLICATES RosbagStorage_INCLUDE_DIRS)
  list(REMOVE_ITEM RosbagStorage_INCLUDE_DIRS /usr/include)
  set_target_properties(RosbagStorage::RosbagStorage PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${RosbagStorage_INCLUDE_DIRS}"
    INTERFACE_LINK_LIBRARIES "${RosbagStorage_LIBRARIES}")
endif()
