"""Command lines: argparse -> one library call each (``python -m handover_drake.<verb>`` runs them)."""
