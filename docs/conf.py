"""Sphinx configuration of the hydraulic_ros documentation (``make docs``: warnings are errors)."""
import os
import sys

sys.path.insert(0, os.path.abspath(".."))

project = "hydraulic_ros"
author = "hydraulic_ros developers"
copyright = "2026, hydraulic_ros developers"  # noqa: A001 - Sphinx's name
extensions = ["myst_parser", "sphinx.ext.autodoc", "numpydoc", "sphinx.ext.mathjax"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
master_doc = "index"
exclude_patterns = ["_build"]
myst_enable_extensions = ["colon_fence"]
myst_heading_anchors = 3
numpydoc_show_class_members = False
numpydoc_validation_checks = set()
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_mock_imports = ["rclpy", "rcl_interfaces", "std_msgs", "sensor_msgs", "rosgraph_msgs", "lifecycle_msgs",
                        "builtin_interfaces", "launch", "launch_ros", "ament_index_python"]
html_theme = "alabaster"
html_static_path = []
nitpicky = False
suppress_warnings = ["myst.header"]
