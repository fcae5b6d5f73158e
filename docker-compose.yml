# Scale-out: PostgreSQL, Redis and any number of workers (`docker compose up --scale worker=8`).
# On one machine without Docker, `sasslab worker` alone uses SQLite and an embedded broker.
services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: sasslab
      POSTGRES_PASSWORD: sasslab
      POSTGRES_DB: sasslab
    volumes: [postgres:/var/lib/postgresql/data]
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U sasslab"]
      interval: 2s
      retries: 30

  redis:
    image: redis:7
    # Runs are never lost with Redis's data: the workers' sweep sends again a queued run
    # whose message a restart dropped. Persistence only saves that wait.
    command: ["redis-server", "--appendonly", "yes"]
    volumes: [redis:/data]

  migrate:
    build: .
    command: ["sasslab", "db", "upgrade"]
    environment: &platform
      DATABASE_URL: postgresql+psycopg://sasslab:sasslab@postgres:5432/sasslab
      REDIS_URL: redis://redis:6379/0
    depends_on:
      postgres: {condition: service_healthy}

  worker:
    build: .
    command: ["sasslab", "worker", "--concurrency", "2"]
    environment: *platform
    # bubblewrap makes mount, PID and network namespaces: the container needs the right
    # to (Docker's default seccomp and AppArmor profiles refuse it).
    cap_add: [SYS_ADMIN]
    security_opt: ["seccomp=unconfined", "apparmor=unconfined"]
    depends_on:
      migrate: {condition: service_completed_successfully}
      redis: {condition: service_started}

volumes:
  postgres:
  redis:
