cmake_minimum_required(VERSION 3.16)
project(@PACKAGE@ LANGUAGES C CXX)

if(CMAKE_CXX_COMPILER_ID MATCHES "(GNU|Clang)")
  add_compile_options(-Wall -Wextra)
endif()

find_package(ament_cmake REQUIRED)
set(THIS_PACKAGE_DEPENDS
  controller_interface hardware_interface pluginlib rclcpp rclcpp_lifecycle realtime_tools std_msgs)
foreach(dependency IN ITEMS ${THIS_PACKAGE_DEPENDS})
  find_package(${dependency} REQUIRED)
endforeach()

# the block: a copy of the C library tarek export-controller wrote (include/, src/ of its folder)
set(BLOCK_DIR ${CMAKE_CURRENT_SOURCE_DIR}/block)
file(GLOB BLOCK_SOURCES ${BLOCK_DIR}/src/*.c)
add_library(@NAME@_block STATIC ${BLOCK_SOURCES})
target_include_directories(@NAME@_block PUBLIC ${BLOCK_DIR}/include)
set_target_properties(@NAME@_block PROPERTIES POSITION_INDEPENDENT_CODE ON C_STANDARD 99)
target_link_libraries(@NAME@_block PUBLIC m)
# the arithmetic as written, as tarek compiles it (no fused multiply-add: the same bits as tarek run)
if(CMAKE_C_COMPILER_ID MATCHES "(GNU|Clang)")
  target_compile_options(@NAME@_block PRIVATE @EXACT_FP_FLAGS@)
endif()

add_library(@PACKAGE@ SHARED src/@PACKAGE@.cpp)
target_compile_features(@PACKAGE@ PUBLIC cxx_std_17)
target_include_directories(@PACKAGE@ PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include/@PACKAGE@>)
target_link_libraries(@PACKAGE@ PRIVATE @NAME@_block)
ament_target_dependencies(@PACKAGE@ PUBLIC ${THIS_PACKAGE_DEPENDS})
pluginlib_export_plugin_description_file(controller_interface @PACKAGE@.xml)

install(DIRECTORY include/ DESTINATION include/@PACKAGE@)
install(TARGETS @PACKAGE@ EXPORT export_@PACKAGE@
  ARCHIVE DESTINATION lib LIBRARY DESTINATION lib RUNTIME DESTINATION bin)
ament_export_targets(export_@PACKAGE@ HAS_LIBRARY_TARGET)
ament_export_dependencies(${THIS_PACKAGE_DEPENDS})
ament_package()
