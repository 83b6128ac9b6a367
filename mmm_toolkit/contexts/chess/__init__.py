"""The chess context plug-in (puzzles, hints, attempts, study import); the core never imports it.

Submodules are imported explicitly (e.g. `mmm_toolkit.contexts.chess.puzzles`) so that using one
of them, such as the study importer, does not load python-chess.
"""
