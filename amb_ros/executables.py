"""The executables of amb_ros, derived from the registry (``amb_ros.interfaces``) for
setup.py, the ./amb bootstrap and amb-run.

TARGETS: what each executable runs (module:function): every node of the stack
under its own name, and the tools. Every installed executable enters through
``amb_ros.entry`` (its function of the same name, ``-`` read as ``_``), which makes
a signal quiet before the target's heavy imports start. ROS_EXECUTABLES: what
`ros2 run amb_ros <name>` runs (installed to <prefix>/lib/amb_ros/<name>).
CONSOLE_SCRIPTS: extra names on PATH. Standard library only: this module is
imported before amb_ros is installed.
"""
from amb_ros.interfaces import NODES, TOOLS

TARGETS = {**{n.name: n.target for n in NODES}, **TOOLS}
# names on PATH -> the target they run
ALIASES = {'amb-analyze': 'analyze', 'amb-run': 'run'}

ROS_EXECUTABLES = {name: 'amb_ros.entry:' + name for name in TARGETS}
CONSOLE_SCRIPTS = {alias: 'amb_ros.entry:' + name for alias, name in ALIASES.items()}
