"""One handover trial: its outcome (``outcome.Status``, ``outcome.classify``), the physical
closing check and the scripted handover."""
