"""The executables of amb_ros, one table for setup.py and the ./amb bootstrap.

ROS_EXECUTABLES: what `ros2 run amb_ros <name>` runs (installed to
<prefix>/lib/amb_ros/<name>). CONSOLE_SCRIPTS: extra names on PATH.
Plain data only: this module is imported before amb_ros is installed.
"""
ROS_EXECUTABLES = {
    'plant': 'amb_ros.nodes.plant:main',
    'sensors': 'amb_ros.nodes.sensors:main',
    'axial_controller': 'amb_ros.nodes.controller:main_axial',
    'radial_controller': 'amb_ros.nodes.controller:main_radial',
    'monitor': 'amb_ros.nodes.monitor:main',
    'recorder': 'amb_ros.nodes.recorder:main',
    'hello': 'amb_ros.nodes.hello:main',
    'analyze': 'amb_ros.analyze:main',
    'run': 'amb_ros.run:main',
}

CONSOLE_SCRIPTS = {
    'amb-analyze': 'amb_ros.analyze:main',
    'amb-run': 'amb_ros.run:main',
}
