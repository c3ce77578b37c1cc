"""The stack's parameters as core objects, in three modules: ``loading`` (a whole
stack YAML validated, and written back), ``builders`` (plant, sensors, laws and
the rest from their parameters) and ``acceptance`` (a law judged by its sampled
loop and its ISO 14839-3 margin). No ROS here."""
from amb_ros.stack.builders import (  # noqa: F401
    Kind, kind_of, state_joints, trip_rules, plant_faults, sensor_faults, magnet_pair, axis_pair,
    plant_params, flexible_rotor, shaft_rotor, contact_model, machine, machine_differences,
    build_plant, build_sensors, rational_setpoints, radial_setpoints, law_gains, build_law,
    lti_spec, lti_specs, unbalance_schedule, build_compensator, injection_plan,
    check_setpoints, voronkov_machine, modal_masses, voronkov_param, operating_points,
    setpoints_of, sensitivity_loops, loops_as_run)
from amb_ros.stack.acceptance import (  # noqa: F401
    params_key, check_stability, check_margin, accept, acceptance, loop_of, safe_injection)
from amb_ros.stack.loading import (  # noqa: F401
    load_stack, stack_yaml)
