"""Experiments: cross-validation and (later) one function per paper analysis."""
