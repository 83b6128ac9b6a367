"""Live sessions in a terminal: console, questionnaires, rows written as they come."""
