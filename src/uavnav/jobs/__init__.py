"""Jobs: each joins the layers below into one run folder, and a command of :mod:`uavnav.cli`
runs it (docs/architecture.md).

``train_run`` (``uavnav train``), ``train_generalist`` (``uavnav train-generalist``),
``held_out`` (``uavnav evaluate``), ``compare`` and ``compare_unknown`` (``uavnav compare``),
``sweep``, ``sweep_cell`` and ``sweep_ray`` (``uavnav sweep``), ``flight_folder``
(``uavnav fly``) and ``navigate`` (``uavnav navigate``). Nothing is imported here, so importing
one job loads only what it needs.
"""
