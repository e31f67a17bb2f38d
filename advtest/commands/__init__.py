"""Command bodies of the ``advtest`` CLI: the top floor, above every engine module."""
