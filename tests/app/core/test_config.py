"""Settings from the environment."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from app.core.config import SecretsDirMissing, Settings, get_settings


def test_defaults_put_everything_in_the_data_dir(clean_settings: pytest.MonkeyPatch, tmp_path: Path) -> None:
    clean_settings.setenv("HOME", str(tmp_path))
    settings = Settings()
    assert settings.data_dir == tmp_path / ".local" / "share" / "sasslab"
    assert settings.effective_database_url == f"sqlite:///{settings.data_dir}/sasslab.db"
    assert settings.broker_dir == settings.data_dir / "broker"
    assert (settings.database_url, settings.redis_url, settings.allow_unsandboxed) == (None, None, False)
    assert (settings.worker_concurrency, settings.max_attempts) == (2, 2)
    assert (settings.stale_after_seconds, settings.requeue_queued_after_seconds) == (30.0, 120.0)


def test_each_field_reads_its_variable(clean_settings: pytest.MonkeyPatch, tmp_path: Path) -> None:
    variables = {
        "DATABASE_URL": "postgresql+psycopg://db/sasslab",
        "REDIS_URL": "redis://broker:6379/0",
        "SASSLAB_DATA_DIR": str(tmp_path),
        "SASSLAB_DEV_ALLOW_UNSANDBOXED": "true",
        "WORKER_CONCURRENCY": "4",
        "STALE_AFTER_SECONDS": "12.5",
        "MAX_ATTEMPTS": "3",
        "REQUEUE_QUEUED_AFTER_SECONDS": "60",
    }
    for name, value in variables.items():
        clean_settings.setenv(name, value)
    settings = Settings()
    assert settings.effective_database_url == "postgresql+psycopg://db/sasslab"
    assert settings.redis_url == "redis://broker:6379/0"
    assert settings.data_dir == tmp_path
    assert settings.allow_unsandboxed is True
    assert (settings.worker_concurrency, settings.stale_after_seconds) == (4, 12.5)
    assert (settings.max_attempts, settings.requeue_queued_after_seconds) == (3, 60.0)


def test_empty_variables_count_as_unset(clean_settings: pytest.MonkeyPatch, tmp_path: Path) -> None:
    clean_settings.setenv("SASSLAB_DATA_DIR", str(tmp_path))
    clean_settings.setenv("DATABASE_URL", "")
    clean_settings.setenv("SASSLAB_DEV_ALLOW_UNSANDBOXED", "")
    settings = Settings()
    assert settings.effective_database_url == f"sqlite:///{tmp_path}/sasslab.db"
    assert settings.allow_unsandboxed is False


def test_the_sandbox_is_turned_off_by_its_full_name_only(clean_settings: pytest.MonkeyPatch) -> None:
    clean_settings.setenv("ALLOW_UNSANDBOXED", "true")
    assert Settings().allow_unsandboxed is False


def test_a_relative_or_home_data_dir_becomes_absolute(
    clean_settings: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    clean_settings.setenv("HOME", str(tmp_path))
    clean_settings.setenv("SASSLAB_DATA_DIR", "~/data")
    assert Settings().data_dir == tmp_path / "data"
    clean_settings.chdir(tmp_path)
    assert Settings(SASSLAB_DATA_DIR=Path("relative")).data_dir == tmp_path / "relative"


def test_passwords_stay_out_of_the_repr(clean_settings: pytest.MonkeyPatch) -> None:
    clean_settings.setenv("DATABASE_URL", "postgresql://sasslab:hunter2@db/sasslab")
    clean_settings.setenv("REDIS_URL", "redis://:hunter3@broker/0")
    settings = Settings()
    assert "hunter" not in repr(settings) and "hunter" not in str(settings)


def test_misnamed_or_invalid_values_are_refused(clean_settings: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValidationError):
        Settings(data_dir="/tmp/x")  # type: ignore[call-arg]
    clean_settings.setenv("WORKER_CONCURRENCY", "0")
    with pytest.raises(ValidationError):
        Settings()


def test_get_settings_is_cached_until_cleared(clean_settings: pytest.MonkeyPatch, tmp_path: Path) -> None:
    first = get_settings()
    assert get_settings() is first
    clean_settings.setenv("SASSLAB_DATA_DIR", str(tmp_path))
    assert get_settings().data_dir == first.data_dir
    get_settings.cache_clear()
    assert get_settings().data_dir == tmp_path


def secrets_folder(root: Path, **files: str) -> Path:
    """A folder of secret files, as Docker mounts at /run/secrets."""
    folder = root / "secrets"
    folder.mkdir()
    for name, text in files.items():
        (folder / name).write_text(text)
    return folder


def test_values_are_read_from_secret_files_without_their_newline(
    clean_settings: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    folder = secrets_folder(
        tmp_path,
        DATABASE_URL="postgresql+psycopg://sasslab:hunter2@db/sasslab\n",
        REDIS_URL="redis://:hunter3@broker:6379/0\n",
        SASSLAB_SECRET_KEY="a key from a file\n",
        WORKER_CONCURRENCY="3\n",
    )
    clean_settings.delenv("SASSLAB_SECRET_KEY", raising=False)
    clean_settings.setenv("SASSLAB_SECRETS_DIR", str(folder))
    settings = get_settings()
    assert settings.database_url == "postgresql+psycopg://sasslab:hunter2@db/sasslab"
    assert settings.redis_url == "redis://:hunter3@broker:6379/0"
    assert settings.secret_key == "a key from a file"
    assert settings.worker_concurrency == 3


def test_the_environment_wins_over_a_secret_file(clean_settings: pytest.MonkeyPatch, tmp_path: Path) -> None:
    folder = secrets_folder(tmp_path, REDIS_URL="redis://from-file/0\n", MAX_ATTEMPTS="5")
    clean_settings.setenv("SASSLAB_SECRETS_DIR", str(folder))
    clean_settings.setenv("REDIS_URL", "redis://from-env/0")
    settings = get_settings()
    assert settings.redis_url == "redis://from-env/0"
    assert settings.max_attempts == 5


def test_secret_files_are_read_only_from_the_folder_named(
    clean_settings: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    secrets_folder(tmp_path, REDIS_URL="redis://from-file/0")
    clean_settings.chdir(tmp_path / "secrets")
    assert get_settings().redis_url is None
    clean_settings.setenv("SASSLAB_SECRETS_DIR", "")
    get_settings.cache_clear()
    assert get_settings().redis_url is None, "empty counts as unset"


def test_a_missing_secrets_folder_is_a_clear_error(
    clean_settings: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    clean_settings.setenv("SASSLAB_SECRETS_DIR", str(tmp_path / "absent"))
    with pytest.raises(SecretsDirMissing, match=r"SASSLAB_SECRETS_DIR .* is not a folder"):
        get_settings()
