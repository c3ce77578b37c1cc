"""The executables of amb_ros, one table for setup.py, the ./amb bootstrap and amb-run.

TARGETS: what each executable runs (module:function). Every installed executable
enters through ``amb_ros.entry`` (its function of the same name, ``-`` read as
``_``), which makes a signal quiet before the target's heavy imports start.
ROS_EXECUTABLES: what `ros2 run amb_ros <name>` runs (installed to
<prefix>/lib/amb_ros/<name>). CONSOLE_SCRIPTS: extra names on PATH.
Plain data only: this module is imported before amb_ros is installed.
"""
TARGETS = {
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
# names on PATH -> the target they run
ALIASES = {'amb-analyze': 'analyze', 'amb-run': 'run'}

ROS_EXECUTABLES = {name: 'amb_ros.entry:' + name for name in TARGETS}
CONSOLE_SCRIPTS = {alias: 'amb_ros.entry:' + name for alias, name in ALIASES.items()}
