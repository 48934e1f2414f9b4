"""IOHprofiler: the bridge and the export, one room.

* :mod:`uavcore.ioh.ids`: the one IOH numbering of the suite (function, instance, name), used by
  both of the others;
* :mod:`uavcore.ioh.bridge`: the UAV problems as ``ioh`` problems (fixed function ids), any
  ``ioh`` problem as a uavcore box problem, and runs of the registry's optimizers logged in
  IOHanalyzer's format (needs the ``ioh`` extra);
* :mod:`uavcore.ioh.export`: existing run records written as IOHanalyzer files (no ``ioh``
  needed), the records admitted as the study's scoring admits them.

Neither module is imported here: the bridge needs the optional ``ioh`` package.
"""
