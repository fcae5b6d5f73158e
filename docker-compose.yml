# The platform on one or several machines: TLS proxy, web processes, PostgreSQL, Redis,
# migrations and any number of sandboxed workers. The README's "Production" section says what
# to set. In short, on the main host:
#   deploy/make-secrets            # once: passwords, the secret key, the services' URLs
#   docker compose up -d --scale worker=3
# and on each further worker host, its secrets pointing at the main host's services
# (deploy/make-secrets --worker-of HOST, with the main host's files):
#   docker compose up -d --no-deps --scale worker=4 worker
#
# Every service uses the host's network: workers on other machines reach PostgreSQL and Redis
# at the host's address with no port publishing or NAT in between, the host's firewall
# decides who may, and each port below can be moved by a variable. PostgreSQL and Redis
# listen on loopback only until SASSLAB_POSTGRES_LISTEN and SASSLAB_REDIS_BIND say otherwise.

x-image: &image
  image: ${SASSLAB_IMAGE:-sasslab:latest}
  build:
    context: .
    network: host
    args: {BASE_IMAGE: "${SASSLAB_BASE_IMAGE:-debian:bookworm-slim}"}

x-platform: &platform
  # DATABASE_URL, REDIS_URL and SASSLAB_SECRET_KEY are read from /run/secrets (SASSLAB_SECRETS_DIR).
  SASSLAB_BASE_URL: https://${SASSLAB_SERVER_NAME:-localhost}:${SASSLAB_HTTPS_PORT:-443}
  SASSLAB_SECURE_COOKIES: "1"
  SASSLAB_TRUSTED_PROXIES: 127.0.0.1
  WORKER_CONCURRENCY: ${SASSLAB_WORKER_CONCURRENCY:-2}

x-app-secrets: &app-secrets [DATABASE_URL, REDIS_URL, SASSLAB_SECRET_KEY]

services:
  postgres:
    build: {context: ., dockerfile: deploy/postgres/Dockerfile, network: host}
    image: sasslab-postgres:15
    network_mode: host
    environment:
      POSTGRES_PORT: ${SASSLAB_POSTGRES_PORT:-5432}
      POSTGRES_LISTEN: ${SASSLAB_POSTGRES_LISTEN:-127.0.0.1}
    secrets: [postgres_password]
    volumes: [postgres:/var/lib/postgresql/data]
    stop_grace_period: 60s
    healthcheck:
      test: ["CMD", "pg_isready", "-q", "-h", "127.0.0.1", "-p", "${SASSLAB_POSTGRES_PORT:-5432}"]
      interval: 5s
      timeout: 5s
      retries: 30
    restart: unless-stopped

  redis:
    build: {context: ., dockerfile: deploy/redis/Dockerfile, network: host}
    image: sasslab-redis:7
    network_mode: host
    environment:
      REDIS_PORT: ${SASSLAB_REDIS_PORT:-6379}
      REDIS_BIND: ${SASSLAB_REDIS_BIND:-127.0.0.1}
    secrets: [redis_password]
    volumes: [redis:/data]
    healthcheck:
      test: ["CMD-SHELL", "REDISCLI_AUTH=$$(cat /run/secrets/redis_password) redis-cli -p ${SASSLAB_REDIS_PORT:-6379} ping | grep -q PONG"]
      interval: 5s
      timeout: 5s
      retries: 30
    restart: unless-stopped

  migrate:
    <<: *image
    network_mode: host
    command: ["sasslab", "db", "upgrade"]
    environment: *platform
    secrets: *app-secrets
    depends_on:
      postgres: {condition: service_healthy}

  web:
    <<: *image
    network_mode: host
    # Several processes; the deadline scheduler runs in whichever holds its lease, so once.
    command:
      - sasslab
      - web
      - --host=127.0.0.1
      - --port=${SASSLAB_WEB_PORT:-8000}
      - --workers=${SASSLAB_WEB_PROCESSES:-2}
    environment: *platform
    secrets: *app-secrets
    volumes: [data:/srv/data]
    healthcheck:
      test: ["CMD", "sasslab", "health", "web", "--url", "http://127.0.0.1:${SASSLAB_WEB_PORT:-8000}/healthz"]
      interval: 10s
      timeout: 10s
      retries: 12
    depends_on:
      migrate: {condition: service_completed_successfully}
      redis: {condition: service_healthy}
    restart: unless-stopped

  proxy:
    build: {context: ., dockerfile: deploy/proxy/Dockerfile, network: host}
    image: sasslab-proxy:latest
    network_mode: host
    environment:
      SERVER_NAME: ${SASSLAB_SERVER_NAME:-localhost}
      HTTPS_PORT: ${SASSLAB_HTTPS_PORT:-443}
      HTTP_PORT: ${SASSLAB_HTTP_PORT:-80}
      WEB_PORT: ${SASSLAB_WEB_PORT:-8000}
    volumes: [tls:/etc/sasslab-tls]
    healthcheck:
      test: ["CMD", "curl", "-fsSk", "-o", "/dev/null", "https://127.0.0.1:${SASSLAB_HTTPS_PORT:-443}/healthz"]
      interval: 10s
      timeout: 5s
      retries: 12
    depends_on:
      web: {condition: service_healthy}
    restart: unless-stopped

  worker:
    <<: *image
    network_mode: host
    command: ["sasslab", "worker", "--loglevel=warning"]
    environment: *platform
    secrets: *app-secrets
    # Root in its own container: bubblewrap makes each jail's namespaces and mounts, and the
    # jailed child then drops to a uid of its own with no capabilities at all.
    user: root
    cap_drop: [ALL]
    cap_add:
      - SYS_ADMIN   # bubblewrap: the jail's mount, PID, UTS, IPC and network namespaces, its mounts
      - NET_ADMIN   # bubblewrap: the loopback interface inside each jail's new network namespace
      - SETUID      # setpriv: the jailed child's own uid
      - SETGID      # setpriv: its own gid, with no supplementary groups
      - SETPCAP     # setpriv: the child's capability bounding set emptied
      - KILL        # the worker ends jailed children, which run as other uids
    security_opt:
      # Docker's default seccomp profile refuses pivot_root even with SYS_ADMIN (and where
      # AppArmor is on, its docker-default profile refuses mount); the participant's code
      # runs under the jail's own seccomp filter, audit hook and limits.
      - seccomp=unconfined
      - apparmor=unconfined
    stop_grace_period: 60s
    healthcheck:
      test: ["CMD", "sasslab", "health", "worker"]
      interval: 10s
      timeout: 10s
      start_period: 120s
      retries: 6
    depends_on:
      migrate: {condition: service_completed_successfully}
      redis: {condition: service_healthy}
    restart: unless-stopped

secrets:
  postgres_password: {file: "${SASSLAB_SECRETS:-./deploy/secrets}/postgres_password"}
  redis_password: {file: "${SASSLAB_SECRETS:-./deploy/secrets}/redis_password"}
  DATABASE_URL: {file: "${SASSLAB_SECRETS:-./deploy/secrets}/DATABASE_URL"}
  REDIS_URL: {file: "${SASSLAB_SECRETS:-./deploy/secrets}/REDIS_URL"}
  SASSLAB_SECRET_KEY: {file: "${SASSLAB_SECRETS:-./deploy/secrets}/SASSLAB_SECRET_KEY"}

volumes:
  postgres:
  redis:
  data:
  tls:
