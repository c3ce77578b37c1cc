# QoS overrides for recording a hand-started amb_ros stack with the stock rosbag2:
#   ros2 bag record -s mcap --qos-profile-overrides-path config/bag_qos.yaml \
#     /clock /amb/rotor/state /amb/coil/current /amb/sensor/position \
#     /amb/sensor/current /amb/axial/voltage /amb/radial/voltage /diagnostics
# ros2 bag record subscribes with depth 10 by default: at 10 kHz a recorder that falls
# behind for a moment loses samples. These are the stack's own QoS (RELIABLE,
# VOLATILE, KEEP_LAST 1000). Under a namespace, prefix every topic (/rig2/amb/...).
/clock: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/amb/rotor/state: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/amb/coil/current: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/amb/sensor/position: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/amb/sensor/current: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/amb/axial/voltage: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/amb/radial/voltage: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/diagnostics: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
