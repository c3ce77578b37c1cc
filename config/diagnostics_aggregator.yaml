# The amb_ros statuses on /diagnostics grouped by machine part, for the ROS 2
# diagnostic_aggregator (REP-107): its aggregator_node publishes them as one tree on
# /diagnostics_agg, which rqt_robot_monitor and Foxglove's diagnostics panels show.
#
#   ros2 run diagnostic_aggregator aggregator_node --ros-args \
#     --params-file $(ros2 pkg prefix amb_ros)/share/amb_ros/config/diagnostics_aggregator.yaml
#
# Every status any amb_ros node publishes falls under exactly one analyzer below (a test
# reads the statuses of a real run and checks it). Status names, level and values:
# docs/interfaces.md (the diagnostics topic) and docs/operations.md. Not a stack
# config: amb-run takes none of it.
/**/analyzers:
  ros__parameters:
    path: AMB
    levitation:                        # lifted off, on the touchdown bearing, linear model
      type: diagnostic_aggregator/GenericAnalyzer
      path: Levitation
      expected: ['amb_ros/levitation']
    rotor:                             # the orbit (ISO 14839-2 zone) and its 1x part
      type: diagnostic_aggregator/GenericAnalyzer
      path: Rotor
      expected: ['amb_ros/orbit', 'amb_ros/synchronous']
    magnets:                           # coil currents, amplifiers at their voltage limit
      type: diagnostic_aggregator/GenericAnalyzer
      path: Magnets and amplifiers
      expected: ['amb_ros/coils', 'amb_ros/saturation']
    margins:                           # ISO 14839-3: the monitor's and each controller's
      type: diagnostic_aggregator/GenericAnalyzer
      path: Stability margins
      expected: ['amb_ros/margin']
      regex: ['^amb_ros/[a-z_]+_controller/margin$']
    protection:                        # trips, injected faults, each node's fault
      type: diagnostic_aggregator/GenericAnalyzer
      path: Protection
      expected: ['amb_ros/protection']
      regex: ['^amb_ros/[a-z_]+/(trip|fault)$']
    loop:                              # lockstep health, foreign publishers, refused inputs
      type: diagnostic_aggregator/GenericAnalyzer
      path: Loop
      expected: ['amb_ros/lockstep', 'amb_ros/graph']
      regex: ['^amb_ros/[a-z_]+/inputs$']
    plant:                             # the plant's final report (finished or fault)
      type: diagnostic_aggregator/GenericAnalyzer
      path: Plant
      expected: ['amb_ros/plant']
