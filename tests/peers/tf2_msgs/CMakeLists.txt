cmake_minimum_required(VERSION 3.20)
project(tf2_msgs)

# Only tf2_msgs/msg/TFMessage (what /tf carries), for the rclpy peers: there
# is no tf2_msgs wheel. scripts/peers/build_msgs.sh copies msg/TFMessage.msg
# from src/msg/std_defs/tf2_msgs__TFMessage.msg, the crate's own definition.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
