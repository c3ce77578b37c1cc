"""amb-analyze: the papers' analyses for any bearing described in YAML (the usage and
the parser: ``amb_ros.cli.analyze.cli``; a module per command)."""

from amb_ros.cli.analyze.cli import build_parser, main  # noqa: E402,F401
