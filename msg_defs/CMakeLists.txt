cmake_minimum_required(VERSION 3.8)
project(tract_estimator_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/EngineTorque.msg"
  "msg/GearState.msg"
  "msg/WheelSpeeds.msg"
  "msg/WheelLoads.msg"
  "msg/TractionState.msg"
  "msg/TorqueCap.msg"
  "msg/FrictionEstimate.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
