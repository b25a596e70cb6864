"""auvsim's tests, one folder per stage of the package (tests/<stage>/test_*.py)."""
