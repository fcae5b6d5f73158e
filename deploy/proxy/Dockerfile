# The reverse proxy: nginx from Debian's packages terminates TLS in front of the web processes.
ARG BASE_IMAGE=debian:bookworm-slim
FROM ${BASE_IMAGE}
RUN apt-get update \
    && apt-get install -y --no-install-recommends nginx openssl gettext-base curl ca-certificates \
    && rm -rf /var/lib/apt/lists/* /etc/nginx/sites-enabled/default
COPY deploy/proxy/nginx.conf.template /etc/nginx/sasslab.conf.template
COPY deploy/proxy/entrypoint.sh /usr/local/bin/proxy-entrypoint
ENTRYPOINT ["proxy-entrypoint"]
