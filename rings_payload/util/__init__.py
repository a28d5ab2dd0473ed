"""Plumbing every stage shares: atomic outputs, JSON text, figures, Dask."""
