"""The stack's steps without ROS: the objects the nodes wrap (``plant``: the plant's
step), which an engine without DDS steps the same way. Layer: above ``stack`` (it
builds with it), below ``nodes``."""
