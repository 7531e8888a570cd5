"""The JSON files of a run folder, one module per file kind: its typed record, how it is
written and how it is read back and checked (docs/run-folder.md).

Every job that writes one of these files and every reader (the report, ``uavnav fly``, the
sweep) goes through its module, so a file's keys, their order and their checks live in one
place. The package sits just above :mod:`uavnav.maps`, so any layer may use it.
"""
