"""The chess puzzle context: puzzles, hints and the Nao chess study's data format."""
