"""The tool's version, in a module of its own so that every module can read
it without importing the package (whose ``__init__`` imports the pipeline)."""

__version__ = "0.1.0"
