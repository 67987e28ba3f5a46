"""Evaluations that reproduce the paper's experiments."""
