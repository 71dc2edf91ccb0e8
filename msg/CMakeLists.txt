cmake_minimum_required(VERSION 3.20)
project(pulsar_nav_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

# The .msg files are also the schema source of truth for the Rust crate
# (src/msg embeds them with include_str!): keep this list in step with
# pulsar_nav::msg::DEFINITIONS.
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ClockReading.msg"
  "msg/CoordinateTime.msg"
  "msg/PulseArrival.msg"
  "msg/SourceResidual.msg"
  "msg/NavFix.msg"
  "msg/DoubleDouble.msg"
  "msg/BeaconDef.msg"
  "msg/SourceDef.msg"
  "msg/SourceSet.msg"
  "msg/Truth.msg"
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
