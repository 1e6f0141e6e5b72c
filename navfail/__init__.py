"""navfail."""
