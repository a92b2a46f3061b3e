"""The pytest plugin (pytest_plugin): parity checks of a user's own .blend files as pytest tests."""
