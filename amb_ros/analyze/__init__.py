"""amb-analyze: the papers' analyses for any bearing described in YAML.

  amb-analyze roa --config config/voronkov_1991.yaml [--optimize] [--png roa.png]
  amb-analyze transient --config config/voronkov_1991.yaml [--png fig4.png]
  amb-analyze offset --config config/starikov_2023.yaml
  amb-analyze roots --config config/starikov_2023.yaml
  amb-analyze loop --config config/default.yaml [--place=-350+606j,-350-606j,-700,-87.5]
  amb-analyze modes --config config/default.yaml [--speeds 0:3200:81] [--png DIR]

Every command takes --json and then prints one JSON object with its numbers.
Exit codes: 0 done, 2 bad input (one line on stderr naming the key and range).
"""

from amb_ros.analyze.cli import build_parser, main  # noqa: E402,F401
