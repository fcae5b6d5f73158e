"""The deployment's files agree with each other and with the README (the stack itself is walked
by `make compose-test`, which needs a Docker engine)."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path
from typing import Any

import yaml

from app.core.db import PROJECT_ROOT

COMPOSE = yaml.safe_load((PROJECT_ROOT / "docker-compose.yml").read_text())
SERVICES: dict[str, Any] = COMPOSE["services"]
README = (PROJECT_ROOT / "README.md").read_text()
PRODUCTION = README[README.index("## Production") : README.index("## Security")]


def test_every_long_running_service_has_a_health_check_and_restarts() -> None:
    for name, service in SERVICES.items():
        if name == "migrate":
            assert "healthcheck" not in service and "restart" not in service, "migrate runs once"
            continue
        assert service["healthcheck"]["test"], name
        assert service["restart"] == "unless-stopped", name


def test_secrets_come_from_files_never_from_the_environment_or_an_image() -> None:
    secret_names = set(COMPOSE["secrets"])
    for name, service in SERVICES.items():
        environment = service.get("environment") or {}
        assert not {"DATABASE_URL", "REDIS_URL", "SASSLAB_SECRET_KEY"} & set(environment), name
        values = [str(value).lower() for value in environment.values()]
        assert not any("password" in value for value in values), name
        assert set(service.get("secrets", [])) <= secret_names, name
    dockerfile = (PROJECT_ROOT / "Dockerfile").read_text()
    assert "SASSLAB_SECRETS_DIR=/run/secrets" in dockerfile
    assert "deploy/secrets" in (PROJECT_ROOT / ".dockerignore").read_text(), "secrets stay out of builds"


def test_make_secrets_writes_every_file_the_compose_file_mounts(tmp_path: Path) -> None:
    folder = tmp_path / "secrets"
    env = {**os.environ, "SASSLAB_SECRETS": str(folder), "SASSLAB_POSTGRES_PORT": "55432"}
    subprocess.run([str(PROJECT_ROOT / "deploy" / "make-secrets")], env=env, check=True, capture_output=True)
    written = {path.name for path in folder.iterdir()}
    mounted = {Path(entry["file"]).name for entry in COMPOSE["secrets"].values()}
    assert written == mounted
    password = (folder / "postgres_password").read_text().strip()
    url = (folder / "DATABASE_URL").read_text().strip()
    assert url == f"postgresql+psycopg://sasslab:{password}@127.0.0.1:55432/sasslab"
    assert folder.stat().st_mode & 0o777 == 0o700, "only the owner lists the folder"
    again = subprocess.run(
        [str(PROJECT_ROOT / "deploy" / "make-secrets")], env=env, check=True, capture_output=True
    )
    assert again.returncode == 0 and (folder / "postgres_password").read_text().strip() == password, (
        "a second run keeps the passwords"
    )


def test_a_worker_host_needs_the_main_hosts_secrets(tmp_path: Path) -> None:
    env = {**os.environ, "SASSLAB_SECRETS": str(tmp_path / "worker")}
    command = [str(PROJECT_ROOT / "deploy" / "make-secrets"), "--worker-of", "10.0.0.5"]
    refused = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    assert refused.returncode != 0 and "copy postgres_password from the main host" in refused.stderr


def test_the_workers_capabilities_are_the_documented_ones() -> None:
    worker = SERVICES["worker"]
    assert worker["cap_drop"] == ["ALL"] and worker["user"] == "root"
    assert set(worker["cap_add"]) == {"SYS_ADMIN", "NET_ADMIN", "SETUID", "SETGID", "SETPCAP", "KILL"}
    for capability in worker["cap_add"]:
        assert f"`{capability}`" in PRODUCTION, f"the README says what {capability} is for"
    for name, service in SERVICES.items():
        if name != "worker":
            assert "cap_add" not in service and "security_opt" not in service, name


def test_every_image_builds_from_the_debian_base() -> None:
    dockerfiles = [PROJECT_ROOT / "Dockerfile", *sorted((PROJECT_ROOT / "deploy").glob("*/Dockerfile"))]
    assert len(dockerfiles) == 4
    for path in dockerfiles:
        text = path.read_text()
        assert "ARG BASE_IMAGE=debian:bookworm-slim\nFROM ${BASE_IMAGE}\n" in text, path
        assert not re.search(r"^(ENV|ARG) .*(PASSWORD|SECRET)", text, re.M), path


def test_the_web_service_runs_several_processes_behind_the_proxy() -> None:
    web, proxy = SERVICES["web"], SERVICES["proxy"]
    command = " ".join(web["command"])
    assert "--workers=${SASSLAB_WEB_PROCESSES:-2}" in command and "--host=127.0.0.1" in command
    assert COMPOSE["x-platform"]["SASSLAB_TRUSTED_PROXIES"] == "127.0.0.1"
    assert proxy["depends_on"]["web"]["condition"] == "service_healthy"
    template = (PROJECT_ROOT / "deploy" / "proxy" / "nginx.conf.template").read_text()
    assert "proxy_set_header X-Forwarded-For $remote_addr;" in template, "replaced, never appended"
    assert "proxy_buffering off;" in template, "the live curve's events pass at once"
