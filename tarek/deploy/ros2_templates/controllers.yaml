# the controller manager's parameters for @PACKAGE@ (load with the robot's ros2_control_node)
controller_manager:
  ros__parameters:
    update_rate: @RATE@  # Hz: the block's sample period is @SAMPLE_PERIOD@ s

    @CONTROLLER@:
      type: @PACKAGE@/@CLASS@

@CONTROLLER@:
  ros__parameters:
    publish_status: true  # ~/status, std_msgs/Float64MultiArray: [@STATUS_LABEL@]
@YAML_PARAMETERS@
