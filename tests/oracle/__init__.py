"""Test-only oracles built outside the add-on (see opensubdiv.py)."""
