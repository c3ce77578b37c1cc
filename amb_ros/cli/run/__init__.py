"""amb-run: start, supervise and report the whole amb_ros stack from one YAML.

A module per job: ``cli`` (the command line and one run), ``inprocess`` (the stack
on one executor; the integration tests use it too), ``processes`` (one process per
node), ``remote`` (a part of a stack split over hosts), ``matrix`` (the fault
matrix), ``graph`` (discovery, namespace, another stack), ``common`` (exit codes,
the run folder).
"""
from amb_ros.cli.run.cli import main
from amb_ros.cli.run.outputs import default_config, params_file
from amb_ros.cli.run.namespace import localhost_only, other_publishers
from amb_ros.cli.run.inprocess import InProcessStack, run_in_process

__all__ = ['main', 'default_config', 'InProcessStack', 'run_in_process', 'params_file',
           'localhost_only', 'other_publishers']
