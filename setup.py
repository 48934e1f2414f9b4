"""Shim for colcon's ``ament_python`` build, which runs ``setup.py``.

Everything (metadata, dependencies, packages, data files, console scripts) is read from
``pyproject.toml``; this file adds nothing to it. The one adjustment: colcon reads the
configured distribution back through ``repr`` and ``ast.literal_eval``, which cannot parse
the ``SpecifierSet`` that setuptools makes of ``requires-python``, so it is kept as the
plain string it was written as.
"""

from setuptools import setup
from setuptools.dist import Distribution


class _Distribution(Distribution):
    def parse_config_files(self, *args, **kwargs):  # noqa: ANN002, ANN003, ANN201 - setuptools' signature
        super().parse_config_files(*args, **kwargs)
        if self.python_requires is not None:
            self.python_requires = str(self.python_requires)
            self.metadata.python_requires = self.python_requires


setup(distclass=_Distribution)
