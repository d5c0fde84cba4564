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


def _numpydoc_template_compiled_once(app):
    """numpydoc 1.11 compiles its Jinja template for every docstring (~2400 here: 15 s of a 37 s build);
    compile it once per builder and hand the same template to every docstring (output unchanged)."""
    import os as _os

    import numpydoc.numpydoc as numpydoc_ext
    from jinja2 import FileSystemLoader
    from jinja2.sandbox import SandboxedEnvironment
    from numpydoc import docscrape_sphinx as ds
    from sphinx.jinja2glue import BuiltinTemplateLoader

    templates = {}
    dirs = [_os.path.join(_os.path.dirname(ds.__file__), "templates")]

    def get_doc_object(obj, what=None, doc=None, config=None, builder=None):
        config = {} if config is None else config
        if id(builder) not in templates:
            if builder is not None:
                loader = BuiltinTemplateLoader()
                loader.init(builder, dirs=dirs)
            else:
                loader = FileSystemLoader(dirs)
            templates[id(builder)] = SandboxedEnvironment(loader=loader).get_template("numpydoc_docstring.rst")
        config["template"] = templates[id(builder)]
        return ds.get_doc_object_orig(obj, what=what, doc=doc, config=config, class_doc=ds.SphinxClassDoc,
                                      func_doc=ds.SphinxFunctionDoc, obj_doc=ds.SphinxObjDoc)

    numpydoc_ext.get_doc_object = get_doc_object


def setup(app):
    _numpydoc_template_compiled_once(app)
