"""Context plug-ins: the task-specific parts (for example chess puzzles) kept outside the core."""
