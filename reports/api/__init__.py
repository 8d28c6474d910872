"""The Python API: one function per command, each taking a Spec, and its result objects."""
