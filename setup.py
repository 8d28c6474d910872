"""Packaging: the package list is derived from the tree (metadata is in pyproject.toml).

The repository root is the package ``eavesguard``; every folder under ``models/``,
``design/`` and ``reports/`` that holds an ``__init__.py`` is a sub-package of it.
"""

from setuptools import find_packages, setup

LAYERS = ("models", "design", "reports")
FOUND = find_packages(where=".", include=[f"{layer}*" for layer in LAYERS])
PACKAGES = ["eavesguard"] + [f"eavesguard.{name}" for name in FOUND]

setup(packages=PACKAGES, package_dir={"eavesguard": "."})
