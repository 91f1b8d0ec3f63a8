"""The ``sawbench`` command line: a thin layer over the library."""
