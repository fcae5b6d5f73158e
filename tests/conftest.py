"""Configuration shared by every test package."""

import pytest


def pytest_configure(config: pytest.Config) -> None:
    """Register the markers the suite uses."""
    config.addinivalue_line(
        "markers", "db: touches a database (SQLite in tmp_path, or SASSLAB_TEST_DATABASE_URL when set)"
    )
