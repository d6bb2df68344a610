"""The bundled task trees (``*.yaml`` here, subtrees in ``lib/``), installed as ``rfgrasp_bt.trees``.

Find them by name with :func:`rfgrasp_bt.bundled.find` (``rfgrasp run single_target``).
"""
