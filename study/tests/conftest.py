"""The study's tests read the repository's shared fixtures (``tests/conftest.py``)."""

from tests.conftest import (  # noqa: F401  (fixtures, found by name)
    exported,
    python,
    quick,
    script_env,
    sim,
)
