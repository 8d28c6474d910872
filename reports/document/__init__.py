"""The design report: its build, the context the sections share, the sections."""
