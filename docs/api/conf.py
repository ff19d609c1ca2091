"""Sphinx configuration of feeddrive's API reference (``make docs``; warnings are errors)."""

project = "feeddrive"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.autosummary", "numpydoc"]
autosummary_generate = True
autosummary_ignore_module_all = False  # a layer lists its __all__, not every module
autodoc_typehints = "none"          # the numpydoc sections state the types
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
html_theme = "alabaster"
exclude_patterns = ["_build"]
templates_path = ["_templates"]
suppress_warnings = ["autosummary.import_cycle"]
