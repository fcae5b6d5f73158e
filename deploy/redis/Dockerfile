# Redis from Debian's packages, on the same base as the platform's image.
ARG BASE_IMAGE=debian:bookworm-slim
FROM ${BASE_IMAGE}
RUN apt-get update \
    && apt-get install -y --no-install-recommends redis-server \
    && rm -rf /var/lib/apt/lists/* \
    && mkdir -p /data && chown redis:redis /data
COPY deploy/redis/entrypoint.sh /usr/local/bin/redis-entrypoint
USER redis
ENTRYPOINT ["redis-entrypoint"]
