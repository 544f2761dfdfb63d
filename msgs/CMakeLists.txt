cmake_minimum_required(VERSION 3.8)
project(toddler_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/CpgState.msg"
  "msg/EpisodeEvent.msg"
  "msg/EpisodeSummary.msg"
  "msg/FootPressure.msg"
  "msg/GroundTruth.msg"
  "msg/PolicyUpdate.msg"
  "msg/SimStatus.msg"
  "msg/StepReward.msg"
  "srv/Reset.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
