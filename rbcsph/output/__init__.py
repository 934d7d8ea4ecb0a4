"""Outputs: files, particle frames, rendering, movies, plots."""
