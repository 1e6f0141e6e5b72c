"""Data plumbing: dataset caches (and, later, splits, datasets and data modules)."""
