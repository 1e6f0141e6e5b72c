"""Human-readable tables and figures."""
