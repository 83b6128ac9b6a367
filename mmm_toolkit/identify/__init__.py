"""Identification: fitting a model to one person's data."""
