"""`mmm experiment`: the study in silico, from simulated training sessions to session 3."""
